#include "forestpilot/core/validity.hpp"

#include <cassert>

namespace forestpilot {

std::string Invalid::message_as(std::string_view name) const {
  std::string m(name);
  m += ' ';
  m += reason;
  return m;
}

const Invalid& Validity::invalid() const {
  assert(invalid_ && "Validity::invalid() of a valid answer");
  return *invalid_;
}

Validity Validity::within(std::string_view outer) const {
  if (!invalid_) return {};
  Invalid nested = *invalid_;
  nested.field = std::string(outer) + "." + nested.field;
  return nested;
}

}  // namespace forestpilot
