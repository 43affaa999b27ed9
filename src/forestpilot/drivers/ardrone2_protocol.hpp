// The AR.Drone 2.0 wire protocols as pure functions on bytes: AT commands (UDP 5556), navdata
// (UDP 5554) and the PaVE framing of the video stream (TCP 5555), after the AR.Drone SDK 2.0
// developer guide.
//
// Nothing here opens a socket, reads a clock or logs. The parsers take untrusted bytes (a packet
// from the network, a capture file, a fuzzer) and never throw, never read out of bounds and never
// allocate more than a documented cap: they return false and, when `error` is not null, store one
// sentence naming the field at fault and what was expected. Encoders are for the driver and the
// emulator; they only throw forestpilot::Error for arguments the protocol cannot carry (a quote
// in an AT*CONFIG string).
//
// Byte order: navdata and PaVE are little endian (the drone's ARM), whatever the host is.
//
// Example, the driver's side:
//
//     std::uint32_t seq = 1;
//     send(at_config_ids(seq++, session, user, app) + at_config(seq++, "general:navdata_demo",
//          "TRUE"));
//     send(at_pcmd(seq++, true, 0.0f, -0.2f, 0.0f, 0.1f));  // fly forward, turn left a bit
//     Navdata nd;
//     std::string why;
//     if (!parse_navdata(datagram, nd, &why)) log(why);
//     else if (nd.drone_state & state_bit::emergency) ...
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace forestpilot::drivers::ardrone2 {

// ---------------------------------------------------------------------------------------------
// AT commands (UDP 5556)
//
// Each command is the ASCII text `AT*NAME=SEQ[,ARG]...\r`. SEQ is the sequence number: the drone
// ignores a command whose number is below the last one it received (the exception, 1, resets
// the count), so a client numbers every command it sends, across all names. Integer arguments
// are decimal; floats travel as the decimal of their IEEE-754 bits read as a signed 32-bit
// integer (-0.8f -> -1085485875); strings are in double quotes, without any escape.

// AT*REF argument. The guide asks for bits 18, 20, 22, 24 and 28 always set (0x11540000); bit 9
// set = take off (and stay flying), cleared = land; bit 8 toggles the emergency state (cut the
// motors when flying, clear an emergency when landed).
enum class Ref { land, takeoff, emergency };
inline constexpr std::uint32_t kRefBase = 0x11540000u;
inline constexpr std::uint32_t kRefTakeoffBit = 1u << 9;
inline constexpr std::uint32_t kRefEmergencyBit = 1u << 8;

// The IEEE-754 bits of `v` as a signed 32-bit integer, as AT commands send floats, and back.
std::int32_t float_bits(float v);
float bits_float(std::int32_t bits);

// "AT*REF=seq,arg\r"; at_ref(1, Ref::takeoff) == "AT*REF=1,290718208\r".
std::string at_ref(std::uint32_t seq, Ref r);

// "AT*PCMD=seq,flag,roll,pitch,gaz,yaw\r". flag is 1 when `progressive` (the drone follows the
// four values), 0 asks it to hover and ignore them. Each value is a fraction of the configured
// maximum in [-1, 1] (clamped here; NaN sends 0): roll > 0 banks right (fly right), pitch > 0
// noses up (fly backward), gaz > 0 climbs, yaw > 0 turns clockwise seen from above. Note that
// these are the opposite of REP 103 (+ left, + counter-clockwise) for roll and yaw.
std::string at_pcmd(std::uint32_t seq, bool progressive, float roll, float pitch, float gaz,
                    float yaw);

// "AT*FTRIM=seq\r": flat trim, tells the drone it is lying on horizontal ground (landed only).
std::string at_ftrim(std::uint32_t seq);

// "AT*COMWDG=seq\r": resets the communication watchdog (state_bit::com_watchdog).
std::string at_comwdg(std::uint32_t seq);

// "AT*CONFIG=seq,\"key\",\"value\"\r". Throws forestpilot::Error when key or value holds a
// double quote, a CR or LF, or a byte outside printable ASCII (the protocol has no escape).
std::string at_config(std::uint32_t seq, std::string_view key, std::string_view value);

// "AT*CONFIG_IDS=seq,\"session\",\"user\",\"app\"\r": in multiconfiguration mode the drone only
// accepts an AT*CONFIG preceded by this with the current ids. Throws like at_config.
std::string at_config_ids(std::uint32_t seq, std::string_view session, std::string_view user,
                          std::string_view app);

// "AT*CTRL=seq,mode,arg\r". Mode 5 (kCtrlAckControlMode) with arg 0 clears
// state_bit::command_ack after the drone acknowledged an AT*CONFIG; mode 4 (kCtrlGetConfig) asks
// for the configuration file on TCP 5559.
inline constexpr int kCtrlGetConfig = 4;
inline constexpr int kCtrlAckControlMode = 5;
std::string at_ctrl(std::uint32_t seq, int mode, int arg);

// The guide caps one UDP packet of AT commands at 1024 bytes.
inline constexpr std::size_t kMaxAtPacket = 1024;
// At most this many arguments per command (the longest documented command has 7).
inline constexpr std::size_t kMaxAtArgs = 16;

// One command of a packet as the drone receives it. `args` hold the raw text of each argument,
// quotes removed for strings; `quoted[i]` says whether argument i was a quoted string.
struct AtCommand {
  std::string name;  // "REF", "PCMD", "CONFIG", ... (upper case, digits, '_')
  std::uint32_t seq = 0;
  std::vector<std::string> args;
  std::vector<bool> quoted;
  bool operator==(const AtCommand&) const = default;
};

// Splits a UDP packet into its commands (appended to `out`, which is cleared first). Strict: every
// command is `AT*NAME=SEQ` (decimal, no leading zero) then `,ARG` repeated, ended by '\r'; an
// unquoted argument is a decimal
// integer with an optional '-', a quoted one printable ASCII without '"'. An empty packet, one
// above kMaxAtPacket bytes, or any malformed command is an error (the whole packet is refused,
// like the drone's parser does). Costs O(size).
bool parse_at_packet(std::span<const std::uint8_t> packet, std::vector<AtCommand>& out,
                     std::string* error);

// The text of one command, as parse_at_packet reads it: format_at_command of every parsed
// command, concatenated, gives back the packet byte for byte.
std::string format_at_command(const AtCommand& c);

// Argument i of `c` as an integer (false when missing, quoted or out of int64) or as a float sent
// as its bits (false when not an int32).
bool arg_int(const AtCommand& c, std::size_t i, std::int64_t& v);
bool arg_float(const AtCommand& c, std::size_t i, float& v);

// ---------------------------------------------------------------------------------------------
// Navdata (UDP 5554, drone -> client)
//
// A packet is a 16-byte header (uint32 magic 0x55667788, uint32 drone_state, uint32 sequence,
// uint32 vision_defined) followed by options: uint16 tag, uint16 size (of the whole option, its
// 4-byte tag and size included), then size - 4 bytes of data. The checksum option (tag 0xFFFF,
// size 8, uint32 sum of every byte of the packet before it) comes last.

inline constexpr std::uint32_t kNavdataHeader = 0x55667788u;
inline constexpr std::size_t kNavdataHeaderSize = 16;
// The SDK's receive buffer; a larger datagram is refused.
inline constexpr std::size_t kMaxNavdataPacket = 4096;
inline constexpr std::uint16_t kTagDemo = 0;
inline constexpr std::uint16_t kTagTime = 1;
inline constexpr std::uint16_t kTagChecksum = 0xFFFF;
inline constexpr std::size_t kDemoOptionSize = 148;
inline constexpr std::size_t kTimeOptionSize = 8;
inline constexpr std::size_t kChecksumOptionSize = 8;

// The drone_state bits of the header (def_ardrone_state_mask_t in the guide).
namespace state_bit {
inline constexpr std::uint32_t flying = 1u << 0;               // 1: flying, 0: landed
inline constexpr std::uint32_t video = 1u << 1;                // video enabled
inline constexpr std::uint32_t vision = 1u << 2;               // vision (tag detection) enabled
inline constexpr std::uint32_t control_algo = 1u << 3;         // 0: euler angles, 1: angular speed
inline constexpr std::uint32_t altitude_control = 1u << 4;     // altitude control active
inline constexpr std::uint32_t user_feedback_start = 1u << 5;  // start button state
inline constexpr std::uint32_t command_ack = 1u << 6;          // an AT*CONFIG was acknowledged
inline constexpr std::uint32_t camera = 1u << 7;               // camera ready
inline constexpr std::uint32_t travelling = 1u << 8;           // travelling enabled
inline constexpr std::uint32_t usb = 1u << 9;                  // USB key ready
inline constexpr std::uint32_t navdata_demo = 1u << 10;        // 1: only the demo option is sent
inline constexpr std::uint32_t navdata_bootstrap = 1u << 11;   // 1: no option sent (bootstrap)
inline constexpr std::uint32_t motors = 1u << 12;              // motors problem
inline constexpr std::uint32_t com_lost = 1u << 13;            // communication lost
inline constexpr std::uint32_t software_fault = 1u << 14;      // software fault detected
inline constexpr std::uint32_t battery_low = 1u << 15;         // battery too low to fly
inline constexpr std::uint32_t user_emergency = 1u << 16;      // user emergency landing
inline constexpr std::uint32_t timer_elapsed = 1u << 17;       // timer elapsed
inline constexpr std::uint32_t magneto_calib = 1u << 18;       // magnetometer needs calibration
inline constexpr std::uint32_t angles_out_of_range = 1u << 19;
inline constexpr std::uint32_t wind = 1u << 20;                // too much wind
inline constexpr std::uint32_t ultrasound = 1u << 21;          // ultrasonic sensor deaf
inline constexpr std::uint32_t cutout = 1u << 22;              // cutout system detected
inline constexpr std::uint32_t pic_version = 1u << 23;         // PIC version number OK
inline constexpr std::uint32_t atcodec_thread = 1u << 24;      // AT codec thread on
inline constexpr std::uint32_t navdata_thread = 1u << 25;      // navdata thread on
inline constexpr std::uint32_t video_thread = 1u << 26;        // video thread on
inline constexpr std::uint32_t acquisition_thread = 1u << 27;  // acquisition thread on
inline constexpr std::uint32_t ctrl_watchdog = 1u << 28;       // control loop late (> 5 ms)
inline constexpr std::uint32_t adc_watchdog = 1u << 29;        // ADC late (> 5 ms)
inline constexpr std::uint32_t com_watchdog = 1u << 30;        // no AT command for too long
inline constexpr std::uint32_t emergency = 1u << 31;           // emergency landing
}  // namespace state_bit

// The lower-case name of drone_state bit `bit` (0-31): "flying", "battery_low", ...; "" above 31.
std::string_view state_bit_name(int bit);

// The major control state, ctrl_state >> 16 of the demo option (CTRL_STATES in the guide), and
// its name ("landed", "flying", "hovering", ...; "unknown" above 9).
inline constexpr std::uint32_t kCtrlDefault = 0, kCtrlInit = 1, kCtrlLanded = 2, kCtrlFlying = 3,
                               kCtrlHovering = 4, kCtrlTest = 5, kCtrlTakingOff = 6,
                               kCtrlGotoFix = 7, kCtrlLanding = 8, kCtrlLooping = 9;
std::string_view ctrl_state_name(std::uint32_t major_state);

// The demo option (tag 0, 148 bytes), field by field in wire order.
struct NavdataDemo {
  std::uint32_t ctrl_state = 0;       // major state << 16 | minor state
  std::uint32_t battery_percent = 0;  // vbat_flying_percentage, 0-100
  float pitch_mdeg = 0;               // theta, milli-degrees, + nose up
  float roll_mdeg = 0;                // phi, milli-degrees, + right wing down
  float yaw_mdeg = 0;                 // psi, milli-degrees, + clockwise seen from above
  std::int32_t altitude_mm = 0;       // the guide's comment says centimetres; firmware 2.x sends mm
  float vx_mmps = 0, vy_mmps = 0, vz_mmps = 0;  // estimated velocity, mm/s
  std::uint32_t frame_index = 0;                // num_frames, streamed frame index
  std::array<float, 9> detection_camera_rot{};  // row-major 3x3
  std::array<float, 3> detection_camera_trans{};
  std::uint32_t detection_tag_index = 0;
  std::uint32_t detection_camera_type = 0;
  std::array<float, 9> drone_camera_rot{};  // row-major 3x3
  std::array<float, 3> drone_camera_trans{};
};

// The layout of every option the SDK 2.0 documents (navdata_common.h: packed structs, little
// endian), as one table: each option is its tag, its name and its fields after the tag and size,
// in wire order. A field is its SDK name, its element type and its element count: the SDK's
// composite types are flattened (matrix33_t: 9 float32_t, row-major; vector31_t: 3 float32_t x,
// y, z; vector21_t: 2; velocities_t: 3; screen_point_t: 2 int32_t x, y), and an array of them
// multiplies the count (vision_detect's matrix33_t rotation[4] is 36 float32_t).
enum class NavdataType : std::uint8_t {
  uint8,
  char8,
  uint16,
  int16,
  uint32,
  int32,
  float32,
  bool32
};
// 1, 2 or 4; bool_t is a 32-bit int.
std::size_t navdata_type_size(NavdataType t);
// The SDK's spelling: "uint8_t", "char", "uint16_t", "int16_t", "uint32_t", "int32_t",
// "float32_t", "bool_t".
std::string_view navdata_type_name(NavdataType t);

struct NavdataField {
  std::string_view name;  // the SDK's name: "vbat_flying_percentage"
  NavdataType type = NavdataType::uint32;
  std::uint16_t count = 1;  // elements; above 1 an array
  std::size_t bytes() const { return navdata_type_size(type) * count; }
};

struct NavdataOptionLayout {
  std::uint16_t tag = 0;
  std::string_view name;  // "demo", "raw_measures", ..., "cks" (the struct's name without navdata_)
  std::span<const NavdataField> fields;
  // 4 (tag and size) plus every field's bytes: the size the option's size field should hold.
  std::size_t size() const;
};

inline constexpr std::uint16_t kTagZimmu3000 = 27;  // the highest tag of the SDK 2.0
// Every documented option, tags 0 to 27 then the checksum (0xFFFF), in tag order.
std::span<const NavdataOptionLayout> navdata_layouts();
// nullptr for a tag the SDK does not document.
const NavdataOptionLayout* find_navdata_layout(std::uint16_t tag);

// One option read by its layout. The elements of the fields that fit wholly in the option's size
// are kept as the bits read (8 and 16-bit ones zero-extended); a field the size cuts, and those
// after it, are not decoded, and bytes past the layout are not read.
struct NavdataOption {
  std::uint16_t tag = 0;
  std::uint16_t size = 0;                       // as the option's size field says (4 included)
  const NavdataOptionLayout* layout = nullptr;  // nullptr: a tag the SDK does not document
  std::size_t fields = 0;                       // fields of `layout` decoded, from the first
  std::vector<std::uint32_t> bits;              // their elements, in order
  std::size_t data_bytes() const { return size - 4u; }
  bool size_matches() const { return layout && size == layout->size(); }
  // The elements of decoded field k (< fields).
  std::span<const std::uint32_t> field(std::size_t k) const;
};

// Decodes one option: `option` holds its tag, its size and at least size - 4 bytes of data (more
// are ignored). False, with `out` reset, when it is shorter than 4 bytes, or its size is below 4
// or above option.size(). Never reads outside `option`. Costs O(size).
bool decode_navdata_option(std::span<const std::uint8_t> option, NavdataOption& out);

// Element `bits` of a field of type t as a number: sign-extended for the signed types, the
// IEEE-754 value for float32_t. Exact: no type is wider than 32 bits.
double navdata_value(NavdataType t, std::uint32_t bits);

// "" when the option is documented and of its layout's size; otherwise one sentence: the size
// found, the layout's, and how many fields were decoded ("option pwm (tag 9) is 60 bytes, its
// layout 76: 21 of 26 fields decoded"); for an unknown tag, its size and data bytes.
std::string navdata_option_warning(const NavdataOption& o);

struct Navdata {
  std::uint32_t drone_state = 0;  // state_bit::*
  std::uint32_t sequence = 0;     // increases by one per packet sent
  std::uint32_t vision_defined = 0;
  std::optional<NavdataDemo> demo;
  // Time option (tag 1): high 11 bits seconds, low 21 bits microseconds, since the drone booted.
  std::optional<std::uint32_t> time_raw;
  // time_raw in seconds; NaN when the packet had no time option.
  double time_s() const;
  bool has_checksum = false;  // the checksum option was present and matched (always, parsed)
  // The tags of the options other than demo, time and the checksum, in packet order: options not
  // decoded into the fields above (the driver needs no more), decoded in `options` only.
  std::vector<std::uint16_t> skipped_tags;
  // Every option of the packet in order, demo, time and the checksum included, decoded by its
  // layout (a documented option of another size too: see NavdataOption).
  std::vector<NavdataOption> options;
};

// Decodes one navdata datagram into `out` (reset first). Checks the magic; walks the options by
// their size, decoding each by its layout into `options`; takes demo and time into their fields
// (each at its documented size, at most once); verifies the checksum option, which must be
// present and the last bytes of the packet (the drone always sends it; without it a corrupt
// option tag could pass for an unknown option). Any other option, of any size, and an unknown
// tag are not errors (navdata_option_warning says what was odd). Errors: shorter than the
// header, above kMaxNavdataPacket, wrong magic, an option size below 4 or running past the end,
// a demo or time option of the wrong size or repeated, no checksum option, a wrong checksum,
// bytes after the checksum. Costs O(size).
bool parse_navdata(std::span<const std::uint8_t> packet, Navdata& out, std::string* error);

// The header, the demo option (if set, 148 bytes), the time option (if set), then the checksum
// option: what the drone sends in navdata_demo mode. skipped_tags and options are not written
// back.
std::vector<std::uint8_t> encode_navdata(const Navdata& nd);

// The checksum the drone computes: the sum of the bytes, as a wrapping uint32.
std::uint32_t navdata_checksum(std::span<const std::uint8_t> bytes);

// ---------------------------------------------------------------------------------------------
// PaVE (TCP 5555, drone -> client): each video frame is a 64-byte parrot_video_encapsulation_t
// header (signature "PaVE", then the fields below in order, little endian) followed by
// payload_size bytes of H.264.

inline constexpr std::size_t kPaveHeaderSize = 64;   // the documented header; header_size >= this
inline constexpr std::size_t kMaxPaveHeader = 1024;  // a larger header_size is taken for garbage
inline constexpr std::size_t kMaxPavePayload = 4u << 20;

// video_codec
inline constexpr std::uint8_t kCodecUnknown = 0, kCodecVlib = 1, kCodecP264 = 2,
                              kCodecMpeg4Visual = 3, kCodecMpeg4Avc = 4;
// frame_type: IDR is "headers followed by an I-frame"; kFrameTypeHeaders carries SPS/PPS only.
inline constexpr std::uint8_t kFrameTypeUnknown = 0, kFrameTypeIdr = 1, kFrameTypeI = 2,
                              kFrameTypeP = 3, kFrameTypeHeaders = 4;
// control bits: an advertisement is a header without payload announcing a frame sent later on
// another socket; last-frame marks the end of the stream.
inline constexpr std::uint8_t kControlFrameAdvertisement = 1u << 0, kControlLastFrame = 1u << 1;

struct PaveHeader {
  std::uint8_t version = 0;
  std::uint8_t video_codec = kCodecMpeg4Avc;
  std::uint16_t header_size = kPaveHeaderSize;  // bytes from the signature to the payload
  std::uint32_t payload_size = 0;
  std::uint16_t encoded_stream_width = 0, encoded_stream_height = 0;  // pixels, multiple of 16
  std::uint16_t display_width = 0, display_height = 0;                // pixels to show
  std::uint32_t frame_number = 0;
  std::uint32_t timestamp_ms = 0;
  std::uint8_t total_chunks = 0, chunk_index = 0;  // unused by the drone
  std::uint8_t frame_type = kFrameTypeUnknown;
  std::uint8_t control = 0;
  std::uint32_t stream_byte_position_lw = 0, stream_byte_position_uw = 0;
  std::uint16_t stream_id = 0;
  std::uint8_t total_slices = 0, slice_index = 0;
  std::uint8_t header1_size = 0, header2_size = 0;  // SPS and PPS sizes in an IDR payload
  std::array<std::uint8_t, 2> reserved2{};
  std::uint32_t advertised_size = 0;
  std::array<std::uint8_t, 12> reserved3{};
  bool operator==(const PaveHeader&) const = default;
};

// A 64-byte header with header_size = 64 and payload_size = payload.size(), then the payload.
std::vector<std::uint8_t> encode_pave(const PaveHeader& h, std::span<const std::uint8_t> payload);

// Decodes the header at the start of `bytes` (at least kPaveHeaderSize). False when the
// signature is not "PaVE" or header_size is below 64 or above kMaxPaveHeader, or payload_size
// above kMaxPavePayload. Does not look at the payload.
bool parse_pave_header(std::span<const std::uint8_t> bytes, PaveHeader& out, std::string* error);

struct PaveFrame {
  PaveHeader header;
  std::vector<std::uint8_t> payload;
};

// A TCP byte stream split into PaVE frames. feed() appends any chunk (a frame may arrive in many
// pieces, several frames in one); next() yields each whole frame once. Where a signature is
// expected but missing, or the header is implausible (header_size below 64 or above
// kMaxPaveHeader, payload_size above kMaxPavePayload), the stream drops bytes up to the next
// "PaVE", counting them in garbage_bytes() and the episode in resyncs(). Header bytes beyond the
// documented 64 are skipped. Memory: one frame (at most kMaxPaveHeader + kMaxPavePayload) plus
// what was fed since next() last returned false; call next() until false after each feed().
class PaveStream {
 public:
  void feed(std::span<const std::uint8_t> bytes);
  bool next(PaveFrame& out);
  std::uint64_t frames() const { return frames_; }
  std::uint64_t garbage_bytes() const { return garbage_; }
  std::uint64_t resyncs() const { return resyncs_; }
  std::size_t buffered() const { return buf_.size() - start_; }

 private:
  void drop(std::size_t n, bool garbage);
  std::vector<std::uint8_t> buf_;
  std::size_t start_ = 0;  // first unread byte of buf_
  bool in_garbage_ = false;
  std::uint64_t frames_ = 0, garbage_ = 0, resyncs_ = 0;
};

}  // namespace forestpilot::drivers::ardrone2
