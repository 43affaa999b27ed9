// Replays the fuzz targets' seed corpora (fuzz/corpus/<target>/) through the same harnesses
// (fuzz/*_fuzzer.cpp, built here with GCC and without libFuzzer): every file must pass the
// round-trip checks, and the seeds taken from valid packets must parse.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

// each harness under its own name
#define LLVMFuzzerTestOneInput fuzz_navdata
#include "../../fuzz/navdata_fuzzer.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_pave
#include "../../fuzz/pave_fuzzer.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_at_packet
#include "../../fuzz/at_packet_fuzzer.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_tello_state
#include "../../fuzz/tello_state_fuzzer.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_tello_reply
#include "../../fuzz/tello_reply_fuzzer.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_pcap
#include "../../fuzz/pcap_fuzzer.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_mavlink
#include "../../fuzz/mavlink_fuzzer.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_mavlink_log
#include "../../fuzz/mavlink_log_fuzzer.cpp"
#undef LLVMFuzzerTestOneInput
#define LLVMFuzzerTestOneInput fuzz_rtp_h264
#include "../../fuzz/rtp_h264_fuzzer.cpp"
#undef LLVMFuzzerTestOneInput

namespace forestpilot::drivers {
namespace {

using Harness = int (*)(const std::uint8_t*, std::size_t);

std::filesystem::path corpus_dir(const std::string& target) {
  return std::filesystem::path(FORESTPILOT_TEST_DATA_DIR) / ".." / ".." / "fuzz" / "corpus" /
         target;
}

std::map<std::string, std::vector<std::uint8_t>> corpus(const std::string& target) {
  std::map<std::string, std::vector<std::uint8_t>> files;
  for (const auto& entry : std::filesystem::directory_iterator(corpus_dir(target))) {
    std::ifstream in(entry.path(), std::ios::binary);
    files[entry.path().filename().string()] =
        std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), {});
  }
  return files;
}

TEST(FuzzCorpus, EveryTargetsSeedsPassTheirHarness) {
  const std::vector<std::pair<std::string, Harness>> targets = {
      {"navdata", fuzz_navdata},         {"pave", fuzz_pave},
      {"at_packet", fuzz_at_packet},     {"tello_state", fuzz_tello_state},
      {"tello_reply", fuzz_tello_reply}, {"pcap", fuzz_pcap},
      {"mavlink", fuzz_mavlink},         {"mavlink_log", fuzz_mavlink_log},
      {"rtp_h264", fuzz_rtp_h264}};
  for (const auto& [name, harness] : targets) {
    const auto files = corpus(name);
    EXPECT_GE(files.size(), 3u) << name;
    for (const auto& [file, bytes] : files) {
      SCOPED_TRACE(name + "/" + file);
      harness(bytes.data(), bytes.size());  // aborts on a broken round trip
    }
  }
}

TEST(FuzzCorpus, SeedsFromValidPacketsParseAndBrokenOnesDoNot) {
  for (const auto& [file, bytes] : corpus("navdata")) {
    ardrone2::Navdata nd;
    std::string why;
    EXPECT_EQ(ardrone2::parse_navdata(bytes, nd, &why), file != "wrong_checksum") << file << why;
  }
  for (const auto& [file, bytes] : corpus("tello_state")) {
    tello::State s;
    std::string why;
    EXPECT_EQ(tello::parse_state(bytes, s, &why), file != "missing_bat") << file << why;
  }
  for (const auto& [file, bytes] : corpus("at_packet")) {
    std::vector<ardrone2::AtCommand> cmds;
    EXPECT_EQ(ardrone2::parse_at_packet(bytes, cmds, nullptr), file != "truncated") << file;
  }
  for (const auto& [file, bytes] : corpus("pcap")) {
    drivers::capture::Pcap pcap;
    std::string why;
    EXPECT_TRUE(drivers::capture::parse_pcap(bytes, pcap, &why)) << file << why;
    EXPECT_FALSE(pcap.packets.empty()) << file;
  }
  for (const auto& [file, bytes] : corpus("mavlink")) {
    // the first byte is the fuzzer's chunk size
    mavlink::Parser p;
    std::span<const std::uint8_t> in = std::span(bytes).subspan(1);
    mavlink::ParseResult r;
    while (p.next(in, r)) {
    }
    while (p.flush(r)) {
    }
    const bool broken = file.starts_with("bad_") || file.starts_with("cut_");
    EXPECT_EQ(p.stats().frames == 0, broken) << file;
  }
  for (const auto& [file, bytes] : corpus("mavlink_log")) {
    // a log whose name says it is damaged has garbage or a cut record; the others are clean
    std::size_t records = 0, other = 0;
    mavlink::TlogItem item;
    for (std::size_t at = 0; mavlink::next_tlog_item(bytes, at, item); at += item.size)
      ++(item.kind == mavlink::TlogItemKind::record ? records : other);
    const bool broken = file.starts_with("bad_") || file.starts_with("cut_");
    EXPECT_EQ(other > 0, broken) << file;
    EXPECT_GT(records, 0u) << file;
    EXPECT_EQ(mavlink::looks_like_tlog(bytes), !file.starts_with("bad_start")) << file;
  }
  const auto pave = corpus("pave");
  ardrone2::PaveStream s;
  s.feed(std::span(pave.at("garbage_between")).subspan(1));
  ardrone2::PaveFrame f;
  int frames = 0;
  while (s.next(f)) ++frames;
  EXPECT_EQ(frames, 3);
  EXPECT_EQ(s.resyncs(), 3u);
}

}  // namespace
}  // namespace forestpilot::drivers
