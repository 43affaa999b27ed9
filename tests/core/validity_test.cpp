// Tests src/forestpilot/core/validity.cpp.
#include "forestpilot/core/validity.hpp"

#include <gtest/gtest.h>

namespace forestpilot {
namespace {

// A struct holding another, as the options structs do.
struct Inner {
  int count = 1;
  Validity is_valid() const {
    if (count < 1)
      return Invalid{"count", "must be at least 1 (got " + std::to_string(count) + ")"};
    return {};
  }
};

struct Outer {
  Inner inner;
  Validity is_valid() const {
    if (const Validity v = inner.is_valid(); !v) return v.within("inner");
    return {};
  }
};

TEST(Validity, DefaultIsValidWithNoMessage) {
  const Validity v;
  EXPECT_TRUE(v);
  EXPECT_EQ(v.message(), "");
  EXPECT_TRUE(v.within("outer"));
}

TEST(Validity, InvalidNamesTheFieldAndTheReason) {
  const Validity v = Inner{.count = 0}.is_valid();
  ASSERT_FALSE(v);
  EXPECT_EQ(v.invalid().field, "count");
  EXPECT_EQ(v.invalid().reason, "must be at least 1 (got 0)");
  EXPECT_EQ(v.message(), "count must be at least 1 (got 0)");
  EXPECT_EQ(v.invalid().message(), v.message());
}

TEST(Validity, TheOuterStructPrefixesTheFieldPath) {
  EXPECT_TRUE(Outer{}.is_valid());
  const Validity v = Outer{.inner = {.count = -2}}.is_valid();
  ASSERT_FALSE(v);
  EXPECT_EQ(v.invalid().field, "inner.count");
  EXPECT_EQ(v.invalid().reason, "must be at least 1 (got -2)");
  EXPECT_EQ(v.message(), "inner.count must be at least 1 (got -2)");
  // deeper nesting and indexed fields compose the same way
  EXPECT_EQ(v.within("outers[3]").invalid().field, "outers[3].inner.count");
}

TEST(Validity, MessageAsSaysTheReasonOfAnotherName) {
  const Invalid invalid{"memory_s", "must be increasing"};
  EXPECT_EQ(invalid.message_as("--memory"), "--memory must be increasing");
  EXPECT_EQ(invalid.message(), "memory_s must be increasing");
}

}  // namespace
}  // namespace forestpilot
