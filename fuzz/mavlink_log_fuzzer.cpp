// Fuzzes the .tlog reader (mavlink_log.hpp): any bytes split into items that are contiguous, never
// empty and inside the input; each record starts with a plausible timestamp and an STX and holds
// its frame's declared size, a cut one less; garbage starts no record. The records' frames go
// through the codec's parser and the generic field reader. Written again as a log of its records
// alone, the input gives back the same records.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "forestpilot/drivers/mavlink_log.hpp"
#include "fuzz_check.hpp"

namespace {

namespace mav = forestpilot::drivers::mavlink;

void mavlink_log_check_item(std::span<const std::uint8_t> log, const mav::TlogItem& item) {
  FUZZ_CHECK(item.size > 0 && item.offset < log.size() && item.size <= log.size() - item.offset);
  if (item.kind == mav::TlogItemKind::garbage) {
    FUZZ_CHECK(!mav::tlog_record_at(log, item.offset));
    return;
  }
  FUZZ_CHECK(mav::tlog_record_at(log, item.offset));
  FUZZ_CHECK(item.time_us >= mav::kTlogEarliest_us && item.time_us < mav::kTlogLatest_us);
  FUZZ_CHECK(item.frame.data() == log.data() + item.offset + mav::kTlogTimeSize);
  FUZZ_CHECK(item.frame.size() + mav::kTlogTimeSize == item.size);
  const std::size_t declared = mav::declared_frame_size(item.frame);
  if (item.kind == mav::TlogItemKind::record)
    FUZZ_CHECK(declared == item.frame.size());
  else
    FUZZ_CHECK(declared == 0 || declared > item.frame.size());
}

// the frame as a datagram: every event's fields read generically
void mavlink_log_parse(std::span<const std::uint8_t> frame) {
  mav::Parser p;
  mav::ParseResult r;
  while (p.next(frame, r) || p.flush(r)) {
    if (r.event != mav::Event::frame) continue;
    const auto fields = mav::field_values(r.frame);
    const mav::MessageDef* def = mav::find_definition(r.frame.msgid);
    FUZZ_CHECK(def != nullptr && fields.size() == def->fields.size());
    for (const mav::FieldValue& v : fields) {
      const std::size_t n = v.def.array_length == 0 ? 1 : v.def.array_length;
      FUZZ_CHECK(v.def.type == "char" ? v.numbers.empty() && v.text.size() <= n
                                      : v.numbers.size() == n && v.text.empty());
    }
  }
  FUZZ_CHECK(p.buffered() == 0);
}

std::vector<mav::TlogItem> mavlink_log_items(std::span<const std::uint8_t> log) {
  std::vector<mav::TlogItem> out;
  mav::TlogItem item;
  std::size_t at = 0;
  while (mav::next_tlog_item(log, at, item)) {
    FUZZ_CHECK(item.offset == at);
    mavlink_log_check_item(log, item);
    at += item.size;
    out.push_back(item);
  }
  FUZZ_CHECK(at == log.size());
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size > (1u << 14)) return -1;
  const std::span<const std::uint8_t> log(data, size);
  const auto items = mavlink_log_items(log);
  FUZZ_CHECK(mav::looks_like_tlog(log) ==
             (!items.empty() && items[0].kind == mav::TlogItemKind::record &&
              (items.size() == 1 || mav::tlog_record_at(log, items[0].size))));
  std::vector<std::uint8_t> again;
  std::vector<const mav::TlogItem*> records;
  for (const mav::TlogItem& item : items) {
    if (item.kind == mav::TlogItemKind::garbage) continue;
    mavlink_log_parse(item.frame);
    if (item.kind != mav::TlogItemKind::record) continue;
    const auto r = mav::tlog_record(item.time_us, item.frame);
    again.insert(again.end(), r.begin(), r.end());
    records.push_back(&item);
  }
  const auto back = mavlink_log_items(again);
  FUZZ_CHECK(back.size() == records.size());
  for (std::size_t k = 0; k < back.size(); ++k)
    FUZZ_CHECK(back[k].kind == mav::TlogItemKind::record &&
               back[k].time_us == records[k]->time_us &&
               std::equal(back[k].frame.begin(), back[k].frame.end(), records[k]->frame.begin(),
                          records[k]->frame.end()));
  FUZZ_CHECK(records.empty() || mav::looks_like_tlog(again));
  return 0;
}
