// The helpers every error message and every number read from text go through.
#include <cstdint>
#include <limits>

#include <gtest/gtest.h>

#include "json_path.hpp"
#include "parse_number.hpp"

namespace magalign {
namespace {

TEST(JsonPath, TokensEscapeTildeAndSlash) {
  EXPECT_EQ(pointer_token("field_T"), "field_T");
  EXPECT_EQ(pointer_token("a/b~c"), "a~1b~0c");
  EXPECT_EQ(split_dotted("alignment.field_T"), (std::vector<std::string>{"alignment", "field_T"}));
  EXPECT_EQ(split_dotted("seed"), (std::vector<std::string>{"seed"}));
  EXPECT_EQ(split_dotted("a..b"), (std::vector<std::string>{"a", "", "b"}));
  EXPECT_EQ(pointer_of_dotted("alignment.field_T"), "/alignment/field_T");
  EXPECT_EQ(pointer_of_dotted("a/b.c~"), "/a~1b/c~0");
}

TEST(ParseNumber, AllOfTheTextInRange) {
  EXPECT_EQ(whole_number_in<long>("42", 1, 100), 42);
  EXPECT_EQ(whole_number_in<long>("-3", -5, 5), -3);
  for (const char* bad : {"", " 4", "4 ", "+4", "4.0", "1e3", "0x10", "101", "0", "abc"})
    EXPECT_FALSE(whole_number_in<long>(bad, 1, 100)) << '"' << bad << '"';
  EXPECT_FALSE(whole_number_in<std::int64_t>("99999999999999999999", 1, std::numeric_limits<std::int64_t>::max()));
  EXPECT_EQ(number_in("2.5e-3", 0, 1), 2.5e-3);
  EXPECT_EQ(number_in("-1", -1, 1), -1.0);
  for (const char* bad : {"", "nan", "inf", "1e400", "1,5", "2", " 0.5", "0.5s"})
    EXPECT_FALSE(number_in(bad, 0, 1)) << '"' << bad << '"';
}

}  // namespace
}  // namespace magalign
