// A refusal of the library's options said in the command line's terms: of the option that sets
// the offending field, not of the field.
//
//   static constexpr OptionOfField kOptions[] = {{"memory_s", "--memory", "e.g. 0.5,2"}};
//   if (const Validity v = o.is_valid(); !v) throw option_error(v.invalid(), kOptions, "features");
//   // "--memory must be increasing; e.g. 0.5,2", or "features: grid_x must be at least 1 (got 0)"
#pragma once

#include <span>
#include <string>
#include <string_view>

#include "forestpilot/core/error.hpp"
#include "forestpilot/core/validity.hpp"

namespace forestpilot::app {

// A command-line option that sets a field of an options struct.
struct OptionOfField {
  std::string_view field;      // the field's path, as Invalid::field names it: "failsafe.x"
  std::string_view option;     // "--battery-land"
  std::string_view hint = {};  // what to give instead, said after the reason and "; "
};

// The option's refusal when an option of `options` sets the field; otherwise the message under
// `what` ("<what>: <field> <reason>").
inline Error option_error(const Invalid& invalid, std::span<const OptionOfField> options,
                          std::string_view what) {
  for (const OptionOfField& o : options) {
    if (o.field != invalid.field) continue;
    std::string m = invalid.message_as(o.option);
    if (!o.hint.empty()) m.append("; ").append(o.hint);
    return Error(m);
  }
  return Error(std::string(what) + ": " + invalid.message());
}

}  // namespace forestpilot::app
