// Errors a user can cause (bad file, wrong dimension, invalid option, unreachable drone).
//
// Every forestpilot::Error carries a message that names the thing at fault and says what to do
// instead, e.g. "model.json: layout has 6099 features but the extractor makes 2329; retrain the
// model or pass --grid 15x7". The command line prints the message and exits non-zero. Internal
// invariants are checked with assert(), not with this type.
#pragma once

#include <stdexcept>
#include <string>

namespace forestpilot {

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace forestpilot
