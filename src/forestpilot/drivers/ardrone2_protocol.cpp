#include "forestpilot/drivers/ardrone2_protocol.hpp"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>

#include "forestpilot/core/error.hpp"

namespace forestpilot::drivers::ardrone2 {

namespace {

bool fail(std::string* error, std::string message) {
  if (error) *error = std::move(message);
  return false;
}

std::string hex(std::uint32_t v) {
  char buf[16];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v, 16);
  return "0x" + std::string(buf, r.ptr);
}

// little-endian reads and writes at an offset the caller has bounds-checked
std::uint16_t get16(std::span<const std::uint8_t> b, std::size_t at) {
  return static_cast<std::uint16_t>(b[at] | (b[at + 1] << 8));
}
std::uint32_t get32(std::span<const std::uint8_t> b, std::size_t at) {
  return static_cast<std::uint32_t>(b[at]) | (static_cast<std::uint32_t>(b[at + 1]) << 8) |
         (static_cast<std::uint32_t>(b[at + 2]) << 16) |
         (static_cast<std::uint32_t>(b[at + 3]) << 24);
}
void put16(std::vector<std::uint8_t>& out, std::uint16_t v) {
  out.push_back(static_cast<std::uint8_t>(v & 0xFF));
  out.push_back(static_cast<std::uint8_t>(v >> 8));
}
void put32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>((v >> (8 * i)) & 0xFF));
}
void putf(std::vector<std::uint8_t>& out, float v) {
  put32(out, std::bit_cast<std::uint32_t>(v));
}

std::string seq_text(std::uint32_t seq) {
  return std::to_string(seq);
}

// a string argument of AT*CONFIG / AT*CONFIG_IDS, quoted
std::string quoted_arg(std::string_view s, std::string_view what) {
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c == '"' || c < 0x20 || c > 0x7E)
      throw Error("AT*CONFIG " + std::string(what) + " '" + std::string(s) +
                  "': holds a quote, a line break or a non-printable byte, which AT commands "
                  "cannot carry; use printable ASCII without '\"'");
  }
  std::string q;
  q.reserve(s.size() + 2);
  q += '"';
  q += s;
  q += '"';
  return q;
}

float clamp_unit(float v) {
  if (std::isnan(v)) return 0.0f;
  return std::clamp(v, -1.0f, 1.0f);
}

bool is_name_char(std::uint8_t c) {
  return (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
}

}  // namespace

std::int32_t float_bits(float v) {
  return std::bit_cast<std::int32_t>(v);
}
float bits_float(std::int32_t bits) {
  return std::bit_cast<float>(bits);
}

std::string at_ref(std::uint32_t seq, Ref r) {
  std::uint32_t arg = kRefBase;
  if (r == Ref::takeoff) arg |= kRefTakeoffBit;
  if (r == Ref::emergency) arg |= kRefEmergencyBit;
  return "AT*REF=" + seq_text(seq) + "," + std::to_string(arg) + "\r";
}

std::string at_pcmd(std::uint32_t seq, bool progressive, float roll, float pitch, float gaz,
                    float yaw) {
  std::string s = "AT*PCMD=" + seq_text(seq) + (progressive ? ",1" : ",0");
  for (const float v : {roll, pitch, gaz, yaw}) {
    s += ',';
    s += std::to_string(float_bits(clamp_unit(v)));
  }
  s += '\r';
  return s;
}

std::string at_ftrim(std::uint32_t seq) {
  return "AT*FTRIM=" + seq_text(seq) + "\r";
}
std::string at_comwdg(std::uint32_t seq) {
  return "AT*COMWDG=" + seq_text(seq) + "\r";
}

std::string at_config(std::uint32_t seq, std::string_view key, std::string_view value) {
  return "AT*CONFIG=" + seq_text(seq) + "," + quoted_arg(key, "key") + "," +
         quoted_arg(value, "value") + "\r";
}

std::string at_config_ids(std::uint32_t seq, std::string_view session, std::string_view user,
                          std::string_view app) {
  return "AT*CONFIG_IDS=" + seq_text(seq) + "," + quoted_arg(session, "session id") + "," +
         quoted_arg(user, "user id") + "," + quoted_arg(app, "application id") + "\r";
}

std::string at_ctrl(std::uint32_t seq, int mode, int arg) {
  return "AT*CTRL=" + seq_text(seq) + "," + std::to_string(mode) + "," + std::to_string(arg) + "\r";
}

bool parse_at_packet(std::span<const std::uint8_t> packet, std::vector<AtCommand>& out,
                     std::string* error) {
  out.clear();
  if (packet.empty()) return fail(error, "AT packet is empty; expected AT*NAME=SEQ,...\\r");
  if (packet.size() > kMaxAtPacket)
    return fail(error, "AT packet of " + std::to_string(packet.size()) +
                           " bytes is above the documented maximum of " +
                           std::to_string(kMaxAtPacket));
  std::size_t i = 0;
  const std::size_t n = packet.size();
  while (i < n) {
    const std::string where =
        "AT command " + std::to_string(out.size() + 1) + " (byte " + std::to_string(i) + ")";
    if (n - i < 3 || packet[i] != 'A' || packet[i + 1] != 'T' || packet[i + 2] != '*')
      return fail(error, where + ": does not start with AT*");
    i += 3;
    AtCommand c;
    while (i < n && is_name_char(packet[i])) c.name.push_back(static_cast<char>(packet[i++]));
    if (c.name.empty()) return fail(error, where + ": no command name after AT*");
    if (i >= n || packet[i] != '=')
      return fail(error, where + " AT*" + c.name + ": expected '=' after the name");
    ++i;
    // sequence number
    const std::size_t seq_begin = i;
    while (i < n && packet[i] >= '0' && packet[i] <= '9') ++i;
    const auto* first = reinterpret_cast<const char*>(packet.data()) + seq_begin;
    const auto* last = reinterpret_cast<const char*>(packet.data()) + i;
    const auto seq_r = std::from_chars(first, last, c.seq);
    if (seq_begin == i || seq_r.ec != std::errc() || seq_r.ptr != last)
      return fail(error, where + " AT*" + c.name + ": sequence number is not a uint32");
    if (i - seq_begin > 1 && packet[seq_begin] == '0')
      return fail(error, where + " AT*" + c.name + ": sequence number has leading zeros");
    // arguments
    while (i < n && packet[i] == ',') {
      ++i;
      if (c.args.size() == kMaxAtArgs)
        return fail(error, where + " AT*" + c.name + ": more than " + std::to_string(kMaxAtArgs) +
                               " arguments");
      std::string arg;
      bool quoted = false;
      if (i < n && packet[i] == '"') {
        quoted = true;
        ++i;
        while (i < n && packet[i] != '"') {
          if (packet[i] < 0x20 || packet[i] > 0x7E)
            return fail(error, where + " AT*" + c.name + ": non-printable byte " + hex(packet[i]) +
                                   " in a string argument");
          arg.push_back(static_cast<char>(packet[i++]));
        }
        if (i >= n)
          return fail(error, where + " AT*" + c.name + ": string argument without closing quote");
        ++i;
      } else {
        if (i < n && packet[i] == '-') arg.push_back(static_cast<char>(packet[i++]));
        while (i < n && packet[i] >= '0' && packet[i] <= '9' && arg.size() <= 20)
          arg.push_back(static_cast<char>(packet[i++]));
        if (arg.empty() || arg == "-" || arg.size() > 20)
          return fail(error, where + " AT*" + c.name + ": argument " +
                                 std::to_string(c.args.size() + 1) +
                                 " is neither a decimal integer nor a quoted string");
      }
      c.args.push_back(std::move(arg));
      c.quoted.push_back(quoted);
    }
    if (i >= n) return fail(error, where + " AT*" + c.name + ": truncated, no final '\\r'");
    if (packet[i] != '\r')
      return fail(error, where + " AT*" + c.name + ": unexpected byte " + hex(packet[i]) +
                             " where ',' or '\\r' was expected");
    ++i;
    out.push_back(std::move(c));
  }
  return true;
}

std::string format_at_command(const AtCommand& c) {
  std::string s = "AT*" + c.name + "=" + seq_text(c.seq);
  for (std::size_t i = 0; i < c.args.size(); ++i) {
    const bool q = i < c.quoted.size() && c.quoted[i];
    s += q ? ",\"" + c.args[i] + "\"" : "," + c.args[i];
  }
  return s + "\r";
}

bool arg_int(const AtCommand& c, std::size_t i, std::int64_t& v) {
  if (i >= c.args.size() || (i < c.quoted.size() && c.quoted[i])) return false;
  const std::string& a = c.args[i];
  std::int64_t x = 0;
  const auto r = std::from_chars(a.data(), a.data() + a.size(), x);
  if (a.empty() || r.ec != std::errc() || r.ptr != a.data() + a.size()) return false;
  v = x;
  return true;
}

bool arg_float(const AtCommand& c, std::size_t i, float& v) {
  std::int64_t x = 0;
  if (!arg_int(c, i, x) || x < std::numeric_limits<std::int32_t>::min() ||
      x > std::numeric_limits<std::int32_t>::max())
    return false;
  v = bits_float(static_cast<std::int32_t>(x));
  return true;
}

// ---------------------------------------------------------------------------------------------
// navdata

std::string_view state_bit_name(int bit) {
  static constexpr std::array<std::string_view, 32> kNames = {"flying",
                                                              "video",
                                                              "vision",
                                                              "control_algo",
                                                              "altitude_control",
                                                              "user_feedback_start",
                                                              "command_ack",
                                                              "camera",
                                                              "travelling",
                                                              "usb",
                                                              "navdata_demo",
                                                              "navdata_bootstrap",
                                                              "motors",
                                                              "com_lost",
                                                              "software_fault",
                                                              "battery_low",
                                                              "user_emergency",
                                                              "timer_elapsed",
                                                              "magneto_calib",
                                                              "angles_out_of_range",
                                                              "wind",
                                                              "ultrasound",
                                                              "cutout",
                                                              "pic_version",
                                                              "atcodec_thread",
                                                              "navdata_thread",
                                                              "video_thread",
                                                              "acquisition_thread",
                                                              "ctrl_watchdog",
                                                              "adc_watchdog",
                                                              "com_watchdog",
                                                              "emergency"};
  if (bit < 0 || bit > 31) return "";
  return kNames[static_cast<std::size_t>(bit)];
}

std::string_view ctrl_state_name(std::uint32_t major_state) {
  static constexpr std::array<std::string_view, 10> kNames = {
      "default", "init",       "landed",   "flying",  "hovering",
      "test",    "taking_off", "goto_fix", "landing", "looping"};
  if (major_state >= kNames.size()) return "unknown";
  return kNames[major_state];
}

double Navdata::time_s() const {
  if (!time_raw) return std::numeric_limits<double>::quiet_NaN();
  return static_cast<double>(*time_raw >> 21) + static_cast<double>(*time_raw & 0x1FFFFFu) * 1e-6;
}

std::uint32_t navdata_checksum(std::span<const std::uint8_t> bytes) {
  std::uint32_t sum = 0;
  for (const std::uint8_t b : bytes) sum += b;
  return sum;
}

// ---------------------------------------------------------------------------------------------
// The options' layouts, from navdata_common.h of the SDK 2.0

namespace {

using T = NavdataType;
constexpr NavdataField fd(std::string_view name, NavdataType type, std::uint16_t count = 1) {
  return NavdataField{name, type, count};
}
// the SDK's composite types, flattened
constexpr std::uint16_t kMatrix33 = 9, kVector31 = 3, kVector21 = 2, kScreenPoint = 2;
constexpr std::uint16_t kAccs = 3, kGyros = 3;  // NB_ACCS, NB_GYROS
constexpr std::uint16_t kDetections = 4;        // NB_NAVDATA_DETECTION_RESULTS
constexpr std::uint16_t kTrackers = 6 * 5;      // DEFAULT_NB_TRACKERS_WIDTH x HEIGHT
constexpr std::uint16_t kCustomTimes = 20;      // NAVDATA_MAX_CUSTOM_TIME_SAVE

constexpr std::array kDemo = {
    fd("ctrl_state", T::uint32),
    fd("vbat_flying_percentage", T::uint32),
    fd("theta", T::float32),
    fd("phi", T::float32),
    fd("psi", T::float32),
    fd("altitude", T::int32),
    fd("vx", T::float32),
    fd("vy", T::float32),
    fd("vz", T::float32),
    fd("num_frames", T::uint32),
    fd("detection_camera_rot", T::float32, kMatrix33),
    fd("detection_camera_trans", T::float32, kVector31),
    fd("detection_tag_index", T::uint32),
    fd("detection_camera_type", T::uint32),
    fd("drone_camera_rot", T::float32, kMatrix33),
    fd("drone_camera_trans", T::float32, kVector31),
};
constexpr std::array kTime = {fd("time", T::uint32)};
constexpr std::array kRawMeasures = {
    fd("raw_accs", T::uint16, kAccs),
    fd("raw_gyros", T::int16, kGyros),
    fd("raw_gyros_110", T::int16, 2),
    fd("vbat_raw", T::uint32),
    fd("us_debut_echo", T::uint16),
    fd("us_fin_echo", T::uint16),
    fd("us_association_echo", T::uint16),
    fd("us_distance_echo", T::uint16),
    fd("us_courbe_temps", T::uint16),
    fd("us_courbe_valeur", T::uint16),
    fd("us_courbe_ref", T::uint16),
    fd("flag_echo_ini", T::uint16),
    fd("nb_echo", T::uint16),
    fd("sum_echo", T::uint32),
    fd("alt_temp_raw", T::int32),
    fd("gradient", T::int16),
};
constexpr std::array kPhysMeasures = {
    fd("accs_temp", T::float32),        fd("gyro_temp", T::uint16),
    fd("phys_accs", T::float32, kAccs), fd("phys_gyros", T::float32, kGyros),
    fd("alim3V3", T::uint32),           fd("vrefEpson", T::uint32),
    fd("vrefIDG", T::uint32),
};
constexpr std::array kGyrosOffsets = {fd("offset_g", T::float32, kGyros)};
constexpr std::array kEulerAngles = {fd("theta_a", T::float32), fd("phi_a", T::float32)};
constexpr std::array kReferences = {
    fd("ref_theta", T::int32), fd("ref_phi", T::int32),           fd("ref_theta_I", T::int32),
    fd("ref_phi_I", T::int32), fd("ref_pitch", T::int32),         fd("ref_roll", T::int32),
    fd("ref_yaw", T::int32),   fd("ref_psi", T::int32),           fd("vx_ref", T::float32),
    fd("vy_ref", T::float32),  fd("theta_mod", T::float32),       fd("phi_mod", T::float32),
    fd("k_v_x", T::float32),   fd("k_v_y", T::float32),           fd("k_mode", T::uint32),
    fd("ui_time", T::float32), fd("ui_theta", T::float32),        fd("ui_phi", T::float32),
    fd("ui_psi", T::float32),  fd("ui_psi_accuracy", T::float32), fd("ui_seq", T::int32),
};
constexpr std::array kTrims = {
    fd("angular_rates_trim_r", T::float32),
    fd("euler_angles_trim_theta", T::float32),
    fd("euler_angles_trim_phi", T::float32),
};
constexpr std::array kRcReferences = {
    fd("rc_ref_pitch", T::int32), fd("rc_ref_roll", T::int32), fd("rc_ref_yaw", T::int32),
    fd("rc_ref_gaz", T::int32),   fd("rc_ref_ag", T::int32),
};
constexpr std::array kPwm = {
    fd("motor1", T::uint8),
    fd("motor2", T::uint8),
    fd("motor3", T::uint8),
    fd("motor4", T::uint8),
    fd("sat_motor1", T::uint8),
    fd("sat_motor2", T::uint8),
    fd("sat_motor3", T::uint8),
    fd("sat_motor4", T::uint8),
    fd("gaz_feed_forward", T::float32),
    fd("gaz_altitude", T::float32),
    fd("altitude_integral", T::float32),
    fd("vz_ref", T::float32),
    fd("u_pitch", T::int32),
    fd("u_roll", T::int32),
    fd("u_yaw", T::int32),
    fd("yaw_u_I", T::float32),
    fd("u_pitch_planif", T::int32),
    fd("u_roll_planif", T::int32),
    fd("u_yaw_planif", T::int32),
    fd("u_gaz_planif", T::float32),
    fd("current_motor1", T::uint16),
    fd("current_motor2", T::uint16),
    fd("current_motor3", T::uint16),
    fd("current_motor4", T::uint16),
    fd("altitude_prop", T::float32),
    fd("altitude_der", T::float32),
};
constexpr std::array kAltitude = {
    fd("altitude_vision", T::int32),     fd("altitude_vz", T::float32),
    fd("altitude_ref", T::int32),        fd("altitude_raw", T::int32),
    fd("obs_accZ", T::float32),          fd("obs_alt", T::float32),
    fd("obs_x", T::float32, kVector31),  fd("obs_state", T::uint32),
    fd("est_vb", T::float32, kVector21), fd("est_state", T::uint32),
};
constexpr std::array kVisionRaw = {
    fd("vision_tx_raw", T::float32),
    fd("vision_ty_raw", T::float32),
    fd("vision_tz_raw", T::float32),
};
constexpr std::array kVisionOf = {fd("of_dx", T::float32, 5), fd("of_dy", T::float32, 5)};
constexpr std::array kVision = {
    fd("vision_state", T::uint32),
    fd("vision_misc", T::int32),
    fd("vision_phi_trim", T::float32),
    fd("vision_phi_ref_prop", T::float32),
    fd("vision_theta_trim", T::float32),
    fd("vision_theta_ref_prop", T::float32),
    fd("new_raw_picture", T::int32),
    fd("theta_capture", T::float32),
    fd("phi_capture", T::float32),
    fd("psi_capture", T::float32),
    fd("altitude_capture", T::int32),
    fd("time_capture", T::uint32),
    fd("body_v", T::float32, 3),  // velocities_t
    fd("delta_phi", T::float32),
    fd("delta_theta", T::float32),
    fd("delta_psi", T::float32),
    fd("gold_defined", T::uint32),
    fd("gold_reset", T::uint32),
    fd("gold_x", T::float32),
    fd("gold_y", T::float32),
};
constexpr std::array kVisionPerf = {
    fd("time_szo", T::float32),
    fd("time_corners", T::float32),
    fd("time_compute", T::float32),
    fd("time_tracking", T::float32),
    fd("time_trans", T::float32),
    fd("time_update", T::float32),
    fd("time_custom", T::float32, kCustomTimes),
};
constexpr std::array kTrackersSend = {
    fd("locked", T::int32, kTrackers),
    fd("point", T::int32, kTrackers* kScreenPoint),
};
constexpr std::array kVisionDetect = {
    fd("nb_detected", T::uint32),
    fd("type", T::uint32, kDetections),
    fd("xc", T::uint32, kDetections),
    fd("yc", T::uint32, kDetections),
    fd("width", T::uint32, kDetections),
    fd("height", T::uint32, kDetections),
    fd("dist", T::uint32, kDetections),
    fd("orientation_angle", T::float32, kDetections),
    fd("rotation", T::float32, kDetections* kMatrix33),
    fd("translation", T::float32, kDetections* kVector31),
    fd("camera_source", T::uint32, kDetections),
};
constexpr std::array kWatchdog = {fd("watchdog", T::int32)};
constexpr std::array kAdcDataFrame = {fd("version", T::uint32), fd("data_frame", T::uint8, 32)};
constexpr std::array kVideoStream = {
    fd("quant", T::uint8),
    fd("frame_size", T::uint32),
    fd("frame_number", T::uint32),
    fd("atcmd_ref_seq", T::uint32),
    fd("atcmd_mean_ref_gap", T::uint32),
    fd("atcmd_var_ref_gap", T::float32),
    fd("atcmd_ref_quality", T::uint32),
    fd("out_bitrate", T::uint32),
    fd("desired_bitrate", T::uint32),
    fd("data1", T::int32),
    fd("data2", T::int32),
    fd("data3", T::int32),
    fd("data4", T::int32),
    fd("data5", T::int32),
    fd("tcp_queue_level", T::uint32),
    fd("fifo_queue_level", T::uint32),
};
constexpr std::array kGames = {fd("double_tap_counter", T::uint32),
                               fd("finish_line_counter", T::uint32)};
constexpr std::array kPressureRaw = {
    fd("up", T::int32),
    fd("ut", T::int16),
    fd("Temperature_meas", T::int32),
    fd("Pression_meas", T::int32),
};
constexpr std::array kMagneto = {
    fd("mx", T::int16),
    fd("my", T::int16),
    fd("mz", T::int16),
    fd("magneto_raw", T::float32, kVector31),
    fd("magneto_rectified", T::float32, kVector31),
    fd("magneto_offset", T::float32, kVector31),
    fd("heading_unwrapped", T::float32),
    fd("heading_gyro_unwrapped", T::float32),
    fd("heading_fusion_unwrapped", T::float32),
    fd("magneto_calibration_ok", T::char8),
    fd("magneto_state", T::uint32),
    fd("magneto_radius", T::float32),
    fd("error_mean", T::float32),
    fd("error_var", T::float32),
};
constexpr std::array kWindSpeed = {
    fd("wind_speed", T::float32),
    fd("wind_angle", T::float32),
    fd("wind_compensation_theta", T::float32),
    fd("wind_compensation_phi", T::float32),
    fd("state_x1", T::float32),
    fd("state_x2", T::float32),
    fd("state_x3", T::float32),
    fd("state_x4", T::float32),
    fd("state_x5", T::float32),
    fd("state_x6", T::float32),
    fd("magneto_debug1", T::float32),
    fd("magneto_debug2", T::float32),
    fd("magneto_debug3", T::float32),
};
constexpr std::array kKalmanPressure = {
    fd("offset_pressure", T::float32),
    fd("est_z", T::float32),
    fd("est_zdot", T::float32),
    fd("est_bias_PWM", T::float32),
    fd("est_biais_pression", T::float32),
    fd("offset_US", T::float32),
    fd("prediction_US", T::float32),
    fd("cov_alt", T::float32),
    fd("cov_PWM", T::float32),
    fd("cov_vitesse", T::float32),
    fd("bool_effet_sol", T::bool32),
    fd("somme_inno", T::float32),
    fd("flag_rejet_US", T::bool32),
    fd("u_multisinus", T::float32),
    fd("gaz_altitude", T::float32),
    fd("Flag_multisinus", T::bool32),
    fd("Flag_multisinus_debut", T::bool32),
};
constexpr std::array kHdvideoStream = {
    fd("hdvideo_state", T::uint32),         fd("storage_fifo_nb_packets", T::uint32),
    fd("storage_fifo_size", T::uint32),     fd("usbkey_size", T::uint32),
    fd("usbkey_freespace", T::uint32),      fd("frame_number", T::uint32),
    fd("usbkey_remaining_time", T::uint32),
};
constexpr std::array kWifi = {fd("link_quality", T::uint32)};
constexpr std::array kZimmu3000 = {fd("vzimmuLSB", T::int32), fd("vzfind", T::float32)};
constexpr std::array kCks = {fd("cks", T::uint32)};

constexpr std::array<NavdataOptionLayout, 29> kLayouts = {{
    {kTagDemo, "demo", kDemo},
    {kTagTime, "time", kTime},
    {2, "raw_measures", kRawMeasures},
    {3, "phys_measures", kPhysMeasures},
    {4, "gyros_offsets", kGyrosOffsets},
    {5, "euler_angles", kEulerAngles},
    {6, "references", kReferences},
    {7, "trims", kTrims},
    {8, "rc_references", kRcReferences},
    {9, "pwm", kPwm},
    {10, "altitude", kAltitude},
    {11, "vision_raw", kVisionRaw},
    {12, "vision_of", kVisionOf},
    {13, "vision", kVision},
    {14, "vision_perf", kVisionPerf},
    {15, "trackers_send", kTrackersSend},
    {16, "vision_detect", kVisionDetect},
    {17, "watchdog", kWatchdog},
    {18, "adc_data_frame", kAdcDataFrame},
    {19, "video_stream", kVideoStream},
    {20, "games", kGames},
    {21, "pressure_raw", kPressureRaw},
    {22, "magneto", kMagneto},
    {23, "wind_speed", kWindSpeed},
    {24, "kalman_pressure", kKalmanPressure},
    {25, "hdvideo_stream", kHdvideoStream},
    {26, "wifi", kWifi},
    {kTagZimmu3000, "zimmu_3000", kZimmu3000},
    {kTagChecksum, "cks", kCks},
}};

// The demo option's fields, from its decoded elements (the layout's order).
NavdataDemo demo_of(const NavdataOption& o) {
  NavdataDemo d;
  std::size_t k = 0;
  auto u32 = [&] { return o.bits[k++]; };
  auto f32 = [&] { return std::bit_cast<float>(o.bits[k++]); };
  d.ctrl_state = u32();
  d.battery_percent = u32();
  d.pitch_mdeg = f32();
  d.roll_mdeg = f32();
  d.yaw_mdeg = f32();
  d.altitude_mm = static_cast<std::int32_t>(u32());
  d.vx_mmps = f32();
  d.vy_mmps = f32();
  d.vz_mmps = f32();
  d.frame_index = u32();
  for (float& v : d.detection_camera_rot) v = f32();
  for (float& v : d.detection_camera_trans) v = f32();
  d.detection_tag_index = u32();
  d.detection_camera_type = u32();
  for (float& v : d.drone_camera_rot) v = f32();
  for (float& v : d.drone_camera_trans) v = f32();
  return d;
}

// Takes a demo, time or checksum option into `out`'s fields; false (and `error`) when it breaks
// the packet's rules. `what` names the option; `at` is its offset in `packet`.
bool take_option(std::span<const std::uint8_t> packet, std::size_t at, const NavdataOption& o,
                 const std::string& what, Navdata& out, std::string* error) {
  if (o.tag == kTagDemo) {
    if (o.size != kDemoOptionSize)
      return fail(error, what + ": the demo option is documented as 148 bytes");
    if (out.demo) return fail(error, what + ": a second demo option");
    out.demo = demo_of(o);
  } else if (o.tag == kTagTime) {
    if (o.size != kTimeOptionSize)
      return fail(error, what + ": the time option is documented as 8 bytes");
    if (out.time_raw) return fail(error, what + ": a second time option");
    out.time_raw = o.bits[0];
  } else if (o.tag == kTagChecksum) {
    if (o.size != kChecksumOptionSize)
      return fail(error, what + ": the checksum option is documented as 8 bytes");
    const std::uint32_t expected = navdata_checksum(packet.first(at));
    const std::uint32_t got = o.bits[0];
    if (got != expected)
      return fail(error, what + ": checksum " + hex(got) + " but the bytes before it sum to " +
                             hex(expected) + " (corrupt packet)");
    if (at + o.size != packet.size())
      return fail(error, what + ": " + std::to_string(packet.size() - at - o.size) +
                             " bytes after the checksum, which must be the last option");
    out.has_checksum = true;
  } else {
    out.skipped_tags.push_back(o.tag);
  }
  return true;
}

}  // namespace

std::size_t navdata_type_size(NavdataType t) {
  switch (t) {
    case T::uint8:
    case T::char8:
      return 1;
    case T::uint16:
    case T::int16:
      return 2;
    case T::uint32:
    case T::int32:
    case T::float32:
    case T::bool32:
      return 4;
  }
  return 4;
}

std::string_view navdata_type_name(NavdataType t) {
  switch (t) {
    case T::uint8:
      return "uint8_t";
    case T::char8:
      return "char";
    case T::uint16:
      return "uint16_t";
    case T::int16:
      return "int16_t";
    case T::uint32:
      return "uint32_t";
    case T::int32:
      return "int32_t";
    case T::float32:
      return "float32_t";
    case T::bool32:
      return "bool_t";
  }
  return "";
}

std::size_t NavdataOptionLayout::size() const {
  std::size_t n = 4;
  for (const NavdataField& f : fields) n += f.bytes();
  return n;
}

std::span<const NavdataOptionLayout> navdata_layouts() {
  return kLayouts;
}

const NavdataOptionLayout* find_navdata_layout(std::uint16_t tag) {
  const auto it = std::find_if(kLayouts.begin(), kLayouts.end(),
                               [tag](const NavdataOptionLayout& l) { return l.tag == tag; });
  return it == kLayouts.end() ? nullptr : &*it;
}

std::span<const std::uint32_t> NavdataOption::field(std::size_t k) const {
  if (!layout || k >= fields) return {};
  std::size_t first = 0;
  for (std::size_t i = 0; i < k; ++i) first += layout->fields[i].count;
  return std::span<const std::uint32_t>(bits).subspan(first, layout->fields[k].count);
}

bool decode_navdata_option(std::span<const std::uint8_t> option, NavdataOption& out) {
  out = NavdataOption{};
  if (option.size() < 4) return false;
  const std::uint16_t size = get16(option, 2);
  if (size < 4 || size > option.size()) return false;
  out.tag = get16(option, 0);
  out.size = size;
  out.layout = find_navdata_layout(out.tag);
  if (!out.layout) return true;
  std::size_t at = 4;
  for (const NavdataField& f : out.layout->fields) {
    if (f.bytes() > size - at) break;  // this field does not fit: neither do those after it
    const std::size_t width = navdata_type_size(f.type);
    for (std::size_t e = 0; e < f.count; ++e, at += width)
      out.bits.push_back(width == 1   ? option[at]
                         : width == 2 ? get16(option, at)
                                      : get32(option, at));
    ++out.fields;
  }
  return true;
}

double navdata_value(NavdataType t, std::uint32_t bits) {
  switch (t) {
    case T::int16:
      return static_cast<std::int16_t>(static_cast<std::uint16_t>(bits));
    case T::int32:
    case T::bool32:
      return static_cast<std::int32_t>(bits);
    case T::float32:
      return std::bit_cast<float>(bits);
    default:
      return bits;
  }
}

std::string navdata_option_warning(const NavdataOption& o) {
  const std::string sizes = " is " + std::to_string(o.size) + " bytes";
  if (!o.layout)
    return "option tag " + std::to_string(o.tag) + " is not documented (SDK 2.0): size " +
           std::to_string(o.size) + ", " + std::to_string(o.data_bytes()) + " data bytes";
  if (o.size_matches()) return "";
  return "option " + std::string(o.layout->name) + " (tag " + std::to_string(o.tag) + ")" + sizes +
         ", its layout " + std::to_string(o.layout->size()) + ": " + std::to_string(o.fields) +
         " of " + std::to_string(o.layout->fields.size()) + " fields decoded";
}

bool parse_navdata(std::span<const std::uint8_t> packet, Navdata& out, std::string* error) {
  out = Navdata{};
  const std::size_t n = packet.size();
  if (n < kNavdataHeaderSize)
    return fail(error, "navdata packet of " + std::to_string(n) +
                           " bytes is shorter than the 16-byte header");
  if (n > kMaxNavdataPacket)
    return fail(error, "navdata packet of " + std::to_string(n) + " bytes is above the " +
                           std::to_string(kMaxNavdataPacket) + "-byte maximum");
  const std::uint32_t magic = get32(packet, 0);
  if (magic != kNavdataHeader)
    return fail(error, "navdata header is " + hex(magic) + ", expected 0x55667788");
  out.drone_state = get32(packet, 4);
  out.sequence = get32(packet, 8);
  out.vision_defined = get32(packet, 12);
  std::size_t at = kNavdataHeaderSize;
  while (at < n) {
    const std::string where = "navdata option at byte " + std::to_string(at);
    if (n - at < 4)
      return fail(error, where + ": " + std::to_string(n - at) +
                             " trailing bytes, too few for an option's tag and size");
    const std::uint16_t tag = get16(packet, at);
    const std::uint16_t size = get16(packet, at + 2);
    const std::string what =
        where + " (tag " + std::to_string(tag) + ", size " + std::to_string(size) + ")";
    if (size < 4) return fail(error, what + ": size is below the 4 bytes of tag and size");
    if (size > n - at)
      return fail(error, what + ": runs past the end of the " + std::to_string(n) +
                             "-byte packet (truncated)");
    NavdataOption o;
    decode_navdata_option(packet.subspan(at, size), o);
    if (!take_option(packet, at, o, what, out, error)) return false;
    out.options.push_back(std::move(o));
    at += size;
  }
  if (!out.has_checksum)
    return fail(error, "navdata packet of " + std::to_string(n) +
                           " bytes has no checksum option (tag 0xFFFF) at its end (truncated?)");
  return true;
}

std::vector<std::uint8_t> encode_navdata(const Navdata& nd) {
  std::vector<std::uint8_t> out;
  out.reserve(kNavdataHeaderSize + kDemoOptionSize + kTimeOptionSize + kChecksumOptionSize);
  put32(out, kNavdataHeader);
  put32(out, nd.drone_state);
  put32(out, nd.sequence);
  put32(out, nd.vision_defined);
  if (nd.demo) {
    const NavdataDemo& d = *nd.demo;
    put16(out, kTagDemo);
    put16(out, static_cast<std::uint16_t>(kDemoOptionSize));
    put32(out, d.ctrl_state);
    put32(out, d.battery_percent);
    putf(out, d.pitch_mdeg);
    putf(out, d.roll_mdeg);
    putf(out, d.yaw_mdeg);
    put32(out, static_cast<std::uint32_t>(d.altitude_mm));
    putf(out, d.vx_mmps);
    putf(out, d.vy_mmps);
    putf(out, d.vz_mmps);
    put32(out, d.frame_index);
    for (const float v : d.detection_camera_rot) putf(out, v);
    for (const float v : d.detection_camera_trans) putf(out, v);
    put32(out, d.detection_tag_index);
    put32(out, d.detection_camera_type);
    for (const float v : d.drone_camera_rot) putf(out, v);
    for (const float v : d.drone_camera_trans) putf(out, v);
  }
  if (nd.time_raw) {
    put16(out, kTagTime);
    put16(out, static_cast<std::uint16_t>(kTimeOptionSize));
    put32(out, *nd.time_raw);
  }
  const std::uint32_t sum = navdata_checksum(out);
  put16(out, kTagChecksum);
  put16(out, static_cast<std::uint16_t>(kChecksumOptionSize));
  put32(out, sum);
  return out;
}

// ---------------------------------------------------------------------------------------------
// PaVE

namespace {
constexpr std::array<std::uint8_t, 4> kSignature = {'P', 'a', 'V', 'E'};
}

std::vector<std::uint8_t> encode_pave(const PaveHeader& h, std::span<const std::uint8_t> payload) {
  std::vector<std::uint8_t> out;
  out.reserve(kPaveHeaderSize + payload.size());
  out.insert(out.end(), kSignature.begin(), kSignature.end());
  out.push_back(h.version);
  out.push_back(h.video_codec);
  put16(out, static_cast<std::uint16_t>(kPaveHeaderSize));
  put32(out, static_cast<std::uint32_t>(payload.size()));
  put16(out, h.encoded_stream_width);
  put16(out, h.encoded_stream_height);
  put16(out, h.display_width);
  put16(out, h.display_height);
  put32(out, h.frame_number);
  put32(out, h.timestamp_ms);
  out.push_back(h.total_chunks);
  out.push_back(h.chunk_index);
  out.push_back(h.frame_type);
  out.push_back(h.control);
  put32(out, h.stream_byte_position_lw);
  put32(out, h.stream_byte_position_uw);
  put16(out, h.stream_id);
  out.push_back(h.total_slices);
  out.push_back(h.slice_index);
  out.push_back(h.header1_size);
  out.push_back(h.header2_size);
  out.insert(out.end(), h.reserved2.begin(), h.reserved2.end());
  put32(out, h.advertised_size);
  out.insert(out.end(), h.reserved3.begin(), h.reserved3.end());
  out.insert(out.end(), payload.begin(), payload.end());
  return out;
}

bool parse_pave_header(std::span<const std::uint8_t> b, PaveHeader& h, std::string* error) {
  if (b.size() < kPaveHeaderSize)
    return fail(error, "PaVE header of " + std::to_string(b.size()) +
                           " bytes is shorter than the documented 64");
  if (!std::equal(kSignature.begin(), kSignature.end(), b.begin()))
    return fail(error, "PaVE header does not start with the signature \"PaVE\"");
  h = PaveHeader{};
  h.version = b[4];
  h.video_codec = b[5];
  h.header_size = get16(b, 6);
  h.payload_size = get32(b, 8);
  if (h.header_size < kPaveHeaderSize || h.header_size > kMaxPaveHeader)
    return fail(error, "PaVE header_size " + std::to_string(h.header_size) +
                           " is outside the plausible 64-" + std::to_string(kMaxPaveHeader));
  if (h.payload_size > kMaxPavePayload)
    return fail(error, "PaVE payload_size " + std::to_string(h.payload_size) + " is above the " +
                           std::to_string(kMaxPavePayload) + "-byte cap");
  h.encoded_stream_width = get16(b, 12);
  h.encoded_stream_height = get16(b, 14);
  h.display_width = get16(b, 16);
  h.display_height = get16(b, 18);
  h.frame_number = get32(b, 20);
  h.timestamp_ms = get32(b, 24);
  h.total_chunks = b[28];
  h.chunk_index = b[29];
  h.frame_type = b[30];
  h.control = b[31];
  h.stream_byte_position_lw = get32(b, 32);
  h.stream_byte_position_uw = get32(b, 36);
  h.stream_id = get16(b, 40);
  h.total_slices = b[42];
  h.slice_index = b[43];
  h.header1_size = b[44];
  h.header2_size = b[45];
  std::copy_n(b.begin() + 46, 2, h.reserved2.begin());
  h.advertised_size = get32(b, 48);
  std::copy_n(b.begin() + 52, 12, h.reserved3.begin());
  return true;
}

void PaveStream::feed(std::span<const std::uint8_t> bytes) {
  // compact before growing when most of the buffer has been read
  if (start_ > 0 && start_ >= buf_.size() / 2) {
    buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(start_));
    start_ = 0;
  }
  buf_.insert(buf_.end(), bytes.begin(), bytes.end());
}

void PaveStream::drop(std::size_t n, bool garbage) {
  if (garbage) {
    if (!in_garbage_) ++resyncs_;
    in_garbage_ = true;
    garbage_ += n;
  }
  start_ += n;
  if (start_ == buf_.size()) {
    buf_.clear();
    start_ = 0;
  }
}

bool PaveStream::next(PaveFrame& out) {
  for (;;) {
    const std::span<const std::uint8_t> view(buf_.data() + start_, buf_.size() - start_);
    if (view.size() < kSignature.size()) return false;
    if (!std::equal(kSignature.begin(), kSignature.end(), view.begin())) {
      // skip to the next signature, keeping a tail that may be the start of one
      const auto it =
          std::search(view.begin() + 1, view.end(), kSignature.begin(), kSignature.end());
      std::size_t skip = static_cast<std::size_t>(it - view.begin());
      if (it == view.end()) skip = view.size() - (kSignature.size() - 1);
      drop(skip, true);
      continue;
    }
    if (view.size() < kPaveHeaderSize) return false;
    PaveHeader h;
    if (!parse_pave_header(view, h, nullptr)) {
      drop(1, true);  // a "PaVE" that starts no plausible header: garbage, look further
      continue;
    }
    const std::size_t total = std::size_t{h.header_size} + h.payload_size;
    if (view.size() < total) return false;
    out.header = h;
    out.payload.assign(view.begin() + h.header_size,
                       view.begin() + static_cast<std::ptrdiff_t>(total));
    in_garbage_ = false;
    ++frames_;
    drop(total, false);
    return true;
  }
}

}  // namespace forestpilot::drivers::ardrone2
