// The answer of an options struct's is_valid(): valid, or the offending field and why.
//
// A caller branches on the field (the command line names the option that sets it) instead of
// parsing a message, and the message is composed in one place, Invalid::message():
//
//   Validity FeatureOptions::is_valid() const {
//     if (grid_x < 1) return Invalid{"grid_x", "must be at least 1 (got 0)"};
//     return {};
//   }
//   Validity RolloutOptions::is_valid() const {
//     if (const Validity v = features.is_valid(); !v) return v.within("features");
//     ...
//   }
//   if (const Validity v = options.is_valid(); !v) throw Error("rollout options: " + v.message());
//   // "rollout options: features.grid_x must be at least 1 (got 0)"
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <utility>

namespace forestpilot {

// What is wrong with one field of an options struct.
struct Invalid {
  // The field's path from the struct that was validated: "grid_x", "features.memory_s",
  // "forest.populations[1].radius_m".
  std::string field;
  // What is wrong, and what to do, read after the field's name: "must be >= 0", "needs label".
  std::string reason;

  // "<field> <reason>": "features.memory_s must be increasing".
  std::string message() const { return message_as(field); }
  // The same refusal said of `name`, e.g. the option that sets the field: "--memory must be ...".
  std::string message_as(std::string_view name) const;
};

class [[nodiscard]] Validity {
 public:
  Validity() = default;  // valid
  // Implicit, so that is_valid() can `return Invalid{"field", "reason"};`.
  Validity(Invalid invalid) : invalid_(std::move(invalid)) {}

  // True when valid: `if (!v) throw Error(v.message());`.
  explicit operator bool() const { return !invalid_.has_value(); }

  // The refusal; only when invalid.
  const Invalid& invalid() const;
  // The refusal's message; empty when valid.
  std::string message() const { return invalid_ ? invalid_->message() : std::string(); }

  // This answer as the struct holding the validated one as its field `outer` gives it: the
  // field becomes "outer.field". Valid stays valid.
  Validity within(std::string_view outer) const;

 private:
  std::optional<Invalid> invalid_;
};

}  // namespace forestpilot
