// The streaming CSV reader: header handling, quoting, line ends, numbers, and its messages.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>
#include <sstream>
#include <string>

#include "maghead/csv.hpp"
#include "maghead/error.hpp"

namespace maghead {
namespace {

std::string error_of(const std::string& text) {
  try {
    std::istringstream in(text);
    CsvReader r(in, "log.csv");
    while (r.next()) {
    }
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Csv, HeaderBomCrlfBlankLinesAndQuotes) {
  std::istringstream in("\xEF\xBB\xBFt_s, \"Magnetometer X (uT)\",note\r\n\r\n1.5,2,\"a, \"\"b\"\"\"\r\n  \n3,4,c\n");
  CsvReader r(in, "log.csv");
  ASSERT_EQ(r.header().size(), 3u);
  EXPECT_EQ(r.header()[0], "t_s");
  EXPECT_EQ(r.header()[1], "Magnetometer X (uT)");
  EXPECT_EQ(r.find("note"), 2u);
  ASSERT_TRUE(r.next());
  EXPECT_EQ(r.line_number(), 3u);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r.field(2), "a, \"b\"");
  ASSERT_TRUE(r.next());
  EXPECT_EQ(r.line_number(), 5u);
  EXPECT_EQ(r.field(2), "c");
  EXPECT_FALSE(r.next());
}

TEST(Csv, BadHeaders) {
  EXPECT_NE(error_of("").find("log.csv: empty file"), std::string::npos);
  EXPECT_NE(error_of("\n\n").find("empty file"), std::string::npos);
  EXPECT_NE(error_of("a,b,a\n1,2,3\n").find("log.csv:1: duplicated column 'a'"), std::string::npos);
  EXPECT_NE(error_of("a,,b\n").find("empty column name"), std::string::npos);
  EXPECT_NE(error_of("\"a,b\n").find("unterminated quote"), std::string::npos);
}

TEST(Csv, RequireNamesTheMissingColumnAndTheHeader) {
  std::istringstream in("mx,my\n1,2\n");
  CsvReader r(in, "log.csv");
  try {
    r.require("mz");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "log.csv: missing required column 'mz' (the header has: mx, my)");
  }
}

TEST(Csv, RowWithBrokenQuoteIsReportedNotFatal) {
  std::istringstream in("a,b\n1,\"2\n3,4\n");
  CsvReader r(in, "log.csv");
  ASSERT_TRUE(r.next());
  EXPECT_EQ(r.row_error(), "unterminated quote");
  ASSERT_TRUE(r.next());
  EXPECT_TRUE(r.row_error().empty());
  EXPECT_EQ(r.field(1), "4");
}

TEST(Csv, Numbers) {
  double x = 0;
  EXPECT_EQ(parse_number("1.25", x), NumberStatus::ok);
  EXPECT_EQ(x, 1.25);
  EXPECT_EQ(parse_number(" -3e-2 ", x), NumberStatus::ok);
  EXPECT_EQ(x, -0.03);
  EXPECT_EQ(parse_number("+7", x), NumberStatus::ok);
  EXPECT_EQ(x, 7.0);
  EXPECT_EQ(parse_number("1e-400", x), NumberStatus::ok);  // underflows to 0: a valid tiny number
  EXPECT_EQ(parse_number("", x), NumberStatus::empty);
  EXPECT_EQ(parse_number("  ", x), NumberStatus::empty);
  EXPECT_EQ(parse_number("nan", x), NumberStatus::not_finite);
  EXPECT_EQ(parse_number("-inf", x), NumberStatus::not_finite);
  EXPECT_EQ(parse_number("1e999", x), NumberStatus::not_finite);
  EXPECT_EQ(parse_number("1.2.3", x), NumberStatus::invalid);
  EXPECT_EQ(parse_number("12abc", x), NumberStatus::invalid);
  EXPECT_EQ(parse_number("+", x), NumberStatus::invalid);
  EXPECT_EQ(parse_number("0x10", x), NumberStatus::invalid);
}

// The decimal fast path of parse_number against strtod (correctly rounded in glibc), an independent oracle, and
// its borders: 15 digits (fast) and 16 (fast_float), a trailing or leading point, signs and zeros.
TEST(Csv, DecimalFastPathIsCorrectlyRounded) {
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<int> digits(1, 17), point(0, 17);
  std::uniform_int_distribution<int> digit(0, 9);
  for (int i = 0; i < 200000; ++i) {
    std::string text = i % 3 == 0 ? "-" : "";
    const int n = digits(rng), p = point(rng) % (n + 1);
    for (int k = 0; k < n; ++k) {
      if (k == p && k > 0) text += '.';
      text += static_cast<char>('0' + digit(rng));
    }
    double x = 0;
    ASSERT_EQ(parse_number(text, x), NumberStatus::ok) << text;
    const double want = std::strtod(text.c_str(), nullptr);
    ASSERT_EQ(x, want) << text;
    ASSERT_EQ(std::signbit(x), std::signbit(want)) << text;
  }
  for (const char* text : {"123456789012345", "1234567890123456", "0.000000000000001", "99999999999999.9", "-0.0", "0",
                           "007.50", "1.", ".5", "-.5", "1.5e3", "4503599627370497"}) {
    double x = 0;
    ASSERT_EQ(parse_number(text, x), NumberStatus::ok) << text;
    EXPECT_EQ(x, std::strtod(text, nullptr)) << text;
    EXPECT_EQ(std::signbit(x), std::signbit(std::strtod(text, nullptr))) << text;
  }
  double x = 0;
  EXPECT_EQ(parse_number("-", x), NumberStatus::invalid);
  EXPECT_EQ(parse_number("1.-2", x), NumberStatus::invalid);
  EXPECT_EQ(parse_number("--1", x), NumberStatus::invalid);
}

TEST(Csv, VeryLongLine) {
  std::string line(1 << 20, '9');
  std::istringstream in("a\n" + line + "\n");
  CsvReader r(in, "log.csv");
  ASSERT_TRUE(r.next());
  double x = 0;
  EXPECT_EQ(parse_number(r.field(0), x), NumberStatus::not_finite);
}

}  // namespace
}  // namespace maghead

namespace maghead {
namespace {

TEST(CsvRobust, RowProblemNamesAWrongFieldCount) {
  std::istringstream in("mx,my,mz\n1,2,3\n1,2\n1,2,3,4\n\"1,2\n");
  CsvReader csv(in, "log.csv");
  ASSERT_TRUE(csv.next());
  EXPECT_EQ(csv.row_problem(), "");
  ASSERT_TRUE(csv.next());
  EXPECT_EQ(csv.row_problem(), "expected 3 fields (as the header), got 2");
  ASSERT_TRUE(csv.next());
  EXPECT_EQ(csv.row_problem(), "expected 3 fields (as the header), got 4");
  ASSERT_TRUE(csv.next());
  EXPECT_EQ(csv.row_problem(), "unterminated quote");
}

TEST(CsvRobust, AHugeHeaderIsNotEchoedWhole) {
  // A 1 MB header line without the required column: the message lists the header cut to a few hundred bytes.
  std::string header = "a";
  while (header.size() < (1u << 20)) header += ",column_" + std::to_string(header.size());
  std::istringstream in(header + "\n1\n");
  CsvReader csv(in, "big.csv");
  try {
    csv.require("mx");
    FAIL() << "no exception";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_LT(m.size(), 600u) << m.size();
    EXPECT_NE(m.find("missing required column 'mx'"), std::string::npos);
    EXPECT_NE(m.find(" bytes)"), std::string::npos) << m;
  }
  EXPECT_EQ(excerpt("short"), "short");
  EXPECT_EQ(excerpt(std::string(100, 'x'), 10), std::string(10, 'x') + "... (100 bytes)");
  // Not cut inside a UTF-8 character: "é" is two bytes, C3 A9.
  EXPECT_EQ(excerpt("abcdefghi\xC3\xA9xyz", 10), "abcdefghi... (14 bytes)");
}

}  // namespace
}  // namespace maghead
