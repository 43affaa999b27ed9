// Fuzzes ardrone2::parse_navdata: any datagram is refused or parsed; what parses re-encodes to a
// packet that parses to the same values and encodes to the same bytes. Its options, each decoded
// by its layout, cover the packet after the header, and hold the elements of the fields that fit.
#include <algorithm>
#include <cstdint>
#include <string>

#include "forestpilot/drivers/ardrone2_protocol.hpp"
#include "fuzz_check.hpp"

using namespace forestpilot::drivers::ardrone2;

namespace {

void navdata_check_options(const Navdata& nd, std::size_t size) {
  std::size_t bytes = kNavdataHeaderSize;
  for (const NavdataOption& o : nd.options) {
    bytes += o.size;
    FUZZ_CHECK(o.size >= 4 && o.layout == find_navdata_layout(o.tag));
    if (!o.layout) {
      FUZZ_CHECK(o.fields == 0 && o.bits.empty() && !navdata_option_warning(o).empty());
      continue;
    }
    std::size_t elements = 0, used = 4;
    for (std::size_t k = 0; k < o.fields; ++k) {
      elements += o.layout->fields[k].count;
      used += o.layout->fields[k].bytes();
      FUZZ_CHECK(o.field(k).size() == o.layout->fields[k].count);
    }
    FUZZ_CHECK(o.fields <= o.layout->fields.size() && o.bits.size() == elements && used <= o.size);
    FUZZ_CHECK(o.fields == o.layout->fields.size() ||
               used + o.layout->fields[o.fields].bytes() > o.size);
    FUZZ_CHECK(navdata_option_warning(o).empty() == o.size_matches());
  }
  FUZZ_CHECK(bytes == size);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < kNavdataHeaderSize || size > kMaxNavdataPacket + 16) return -1;  // cheap cases
  Navdata nd;
  std::string why;
  if (!parse_navdata({data, size}, nd, &why)) {
    FUZZ_CHECK(!why.empty());
    return 0;
  }
  FUZZ_CHECK(nd.has_checksum);
  navdata_check_options(nd, size);
  const auto once = encode_navdata(nd);
  Navdata back;
  FUZZ_CHECK(parse_navdata(once, back, &why));
  FUZZ_CHECK(back.drone_state == nd.drone_state && back.sequence == nd.sequence &&
             back.vision_defined == nd.vision_defined && back.time_raw == nd.time_raw &&
             back.demo.has_value() == nd.demo.has_value() && back.skipped_tags.empty());
  FUZZ_CHECK(encode_navdata(back) == once);
  // without unknown options the packet is the encoder's own bytes, unless time came before demo
  if (nd.skipped_tags.empty() && once.size() == size)
    FUZZ_CHECK(std::equal(once.begin(), once.end(), data) || (nd.demo && nd.time_raw));
  return 0;
}
