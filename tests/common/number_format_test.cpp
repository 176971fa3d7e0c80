// number_format.hpp: shortest_number() of random doubles (every bit pattern that is not a NaN)
// reads back bit for bit through std::from_chars and strtod, no decimal with one digit fewer
// reads back, and the notation is the shorter of fixed and exponent (fixed on a tie), as the
// standard defines std::to_chars's plain form; the special values and integers as known texts;
// toml_float() read back by toml++ as a float of the same bits; format_number() against ostream.
#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include <gtest/gtest.h>
#include <toml++/toml.h>

#include "demcal/common/number_format.hpp"

namespace {

using demcal::common::format_number;
using demcal::common::shortest_number;
using demcal::common::shortest_number_plain_nan;
using demcal::common::toml_float;

constexpr double kInf = std::numeric_limits<double>::infinity();
const double kNan = std::numeric_limits<double>::quiet_NaN();
const double kNegativeNan = std::copysign(std::numeric_limits<double>::quiet_NaN(), -1.0);

// Doubles of uniformly random bits, NaNs left out: every exponent, subnormals and both zeros
// (rarely) included.
std::vector<double> random_doubles(std::size_t n) {
  std::mt19937_64 rng(20261222);
  std::vector<double> out;
  while (out.size() < n) {
    const double v = std::bit_cast<double>(rng());
    if (!std::isnan(v)) {
      out.push_back(v);
    }
  }
  return out;
}

bool reads_back(const std::string& text, double v) {
  return std::bit_cast<std::uint64_t>(std::strtod(text.c_str(), nullptr)) ==
         std::bit_cast<std::uint64_t>(v);
}

// The significant digits of a decimal text ("-1.25e-07" -> "125", "0.0034" -> "34",
// "1200" -> "12") and the exponent x of its first digit (value = d.ddd * 10^x).
struct Digits {
  std::string digits;
  int exponent = 0;
};

Digits digits_of(const std::string& text) {
  Digits d;
  const std::size_t e = text.find('e');
  const std::string mantissa = text.substr(0, e);
  const int exp10 = e == std::string::npos ? 0 : std::stoi(text.substr(e + 1));
  const std::size_t point = mantissa.find('.');
  const std::size_t int_digits =
      (point == std::string::npos ? mantissa.size() : point) - (mantissa[0] == '-' ? 1 : 0);
  std::string all;
  for (const char c : mantissa) {
    if (c >= '0' && c <= '9') {
      all += c;
    }
  }
  const std::size_t lead = all.find_first_not_of('0');
  if (lead == std::string::npos) {
    return Digits{"0", 0};
  }
  d.digits = all.substr(lead, all.find_last_not_of('0') - lead + 1);
  d.exponent = exp10 + static_cast<int>(int_digits) - 1 - static_cast<int>(lead);
  return d;
}

// Lengths of the two notations of k significant digits with first-digit exponent x (sign left
// out): exponent form d[.ddd]e±XX (at least two exponent digits), fixed form without exponent.
std::size_t exponent_length(std::size_t k, int x) {
  const std::size_t exp_digits = std::max<std::size_t>(2, std::to_string(std::abs(x)).size());
  return k + (k > 1 ? 1 : 0) + 2 + exp_digits;
}

std::size_t fixed_length(std::size_t k, int x) {
  if (x >= 0) {
    const auto whole = static_cast<std::size_t>(x) + 1;
    return k <= whole ? whole : k + 1;
  }
  return 2 + static_cast<std::size_t>(-x - 1) + k;  // "0." then zeros then the digits
}

// The fewest significant digits p of a decimal that reads back as v (finite, not 0), with the
// exponent x of its first digit: for p = 1, 2, ... the p-digit decimal nearest to |v| (printf
// rounds correctly) and its two neighbours, which bracket v from both sides; the decimals that
// read back form one interval around v, so the first p with one of them that reads back is the
// least.
Digits fewest_digits(double v) {
  for (int p = 1; p <= 17; ++p) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*e", p - 1, std::abs(v));
    const Digits nearest = digits_of(buf);
    const auto pad = static_cast<std::size_t>(p) - nearest.digits.size();
    const long long m = std::stoll(nearest.digits + std::string(pad, '0'));
    for (const long long c : {m - 1, m, m + 1}) {
      std::string text(v < 0 ? "-" : "");
      text += std::to_string(c) + "e" + std::to_string(nearest.exponent - p + 1);
      if (reads_back(text, v)) {
        return digits_of(text);
      }
    }
  }
  ADD_FAILURE() << "no decimal of 17 digits reads back as " << v;
  return {};
}

TEST(NumberFormat, RandomDoublesReadBackBitForBitInTheShortestForm) {
  for (const double v : random_doubles(50000)) {
    const std::string s = shortest_number(v);
    ASSERT_TRUE(reads_back(s, v)) << s;
    double parsed = 0.0;
    const auto res = std::from_chars(s.data(), s.data() + s.size(), parsed);
    ASSERT_EQ(res.ec, std::errc()) << s;
    ASSERT_EQ(res.ptr, s.data() + s.size()) << s;
    ASSERT_EQ(std::bit_cast<std::uint64_t>(parsed), std::bit_cast<std::uint64_t>(v)) << s;
    if (v == 0.0 || std::isinf(v)) {
      continue;  // the texts of SpecialValues
    }
    // The fewest characters: the fewest digits in the shorter notation, fixed on a tie (a fixed
    // integer keeps all its digits, the exact ones).
    const Digits d = fewest_digits(v);
    const std::size_t k = d.digits.size();
    const std::size_t exp_len = exponent_length(k, d.exponent);
    const std::size_t fixed_len = fixed_length(k, d.exponent);
    ASSERT_EQ(s.find('e') != std::string::npos, exp_len < fixed_len) << s;
    ASSERT_EQ(s.size(), (v < 0 ? 1 : 0) + std::min(exp_len, fixed_len)) << s;
  }
}

TEST(NumberFormat, SpecialValues) {
  EXPECT_EQ(shortest_number(kInf), "inf");
  EXPECT_EQ(shortest_number(-kInf), "-inf");
  EXPECT_EQ(shortest_number(kNan), "nan");
  EXPECT_EQ(shortest_number(kNegativeNan), "-nan");
  EXPECT_EQ(shortest_number(0.0), "0");
  EXPECT_EQ(shortest_number(-0.0), "-0");

  EXPECT_EQ(shortest_number_plain_nan(kInf), "inf");
  EXPECT_EQ(shortest_number_plain_nan(-kInf), "-inf");
  EXPECT_EQ(shortest_number_plain_nan(kNan), "nan");
  EXPECT_EQ(shortest_number_plain_nan(kNegativeNan), "nan");
  EXPECT_EQ(shortest_number_plain_nan(-0.0), "-0");

  EXPECT_EQ(toml_float(kInf), "inf");
  EXPECT_EQ(toml_float(-kInf), "-inf");
  EXPECT_EQ(toml_float(kNan), "nan");
  EXPECT_EQ(toml_float(kNegativeNan), "nan");
  EXPECT_EQ(toml_float(0.0), "0.0");
  EXPECT_EQ(toml_float(-0.0), "-0.0");

  // The extremes: the largest double, the smallest normal and subnormal ones.
  EXPECT_EQ(shortest_number(std::numeric_limits<double>::max()), "1.7976931348623157e+308");
  EXPECT_EQ(shortest_number(-std::numeric_limits<double>::min()), "-2.2250738585072014e-308");
  EXPECT_EQ(shortest_number(std::numeric_limits<double>::denorm_min()), "5e-324");
  EXPECT_EQ(shortest_number(0.1), "0.1");
  EXPECT_EQ(shortest_number(1.0 / 3.0), "0.3333333333333333");
  EXPECT_EQ(shortest_number(0.0001), "1e-04");  // 5 characters against "0.0001"'s 6
  EXPECT_EQ(shortest_number(0.001), "0.001");   // a tie with "1e-03": fixed
}

TEST(NumberFormat, Integers) {
  EXPECT_EQ(shortest_number(1.0), "1");
  EXPECT_EQ(shortest_number(-6.0), "-6");
  EXPECT_EQ(shortest_number(10000.0), "10000");  // a tie with "1e+04": fixed
  EXPECT_EQ(shortest_number(100000.0), "1e+05");
  EXPECT_EQ(shortest_number(123456.0), "123456");
  EXPECT_EQ(shortest_number(9007199254740992.0), "9007199254740992");  // 2^53
  EXPECT_EQ(shortest_number(1e22), "1e+22");

  EXPECT_EQ(toml_float(1.0), "1.0");
  EXPECT_EQ(toml_float(-6.0), "-6.0");
  EXPECT_EQ(toml_float(10000.0), "10000.0");
  EXPECT_EQ(toml_float(100000.0), "1e+05");
  EXPECT_EQ(toml_float(9007199254740992.0), "9007199254740992.0");
  EXPECT_EQ(toml_float(1e22), "1e+22");
  EXPECT_EQ(toml_float(0.5), "0.5");
}

// toml++ is a reader of its own: what toml_float writes is a TOML float of the same bits.
void expect_toml_float(double v) {
  const std::string text = "x = " + toml_float(v) + "\n";
  toml::table doc;
  ASSERT_NO_THROW(doc = toml::parse(text)) << text;
  const toml::node* x = doc.get("x");
  ASSERT_NE(x, nullptr) << text;
  ASSERT_TRUE(x->is_floating_point()) << text;
  const double back = x->as_floating_point()->get();
  if (std::isnan(v)) {
    EXPECT_TRUE(std::isnan(back)) << text;
  } else {
    EXPECT_EQ(std::bit_cast<std::uint64_t>(back), std::bit_cast<std::uint64_t>(v)) << text;
  }
}

TEST(NumberFormat, TomlFloatReadsBackAsTheSameFloat) {
  for (const double v : {0.0, -0.0, 1.0, -6.0, 1e5, 1e22, 9007199254740992.0, 0.1, kInf, -kInf,
                         kNan, kNegativeNan}) {
    expect_toml_float(v);
  }
  for (const double v : random_doubles(20000)) {
    expect_toml_float(v);
  }
  for (int i = -1000; i <= 1000; ++i) {
    expect_toml_float(static_cast<double>(i));
  }
}

TEST(NumberFormat, FormatNumberIsOstreamsDefault) {
  for (const double v :
       {0.0, 1.0, 100.0, 1.0 / 3.0, 1e20, 1.5e-7, 123456.0, 1234567.0, -2.5, kInf, -kInf}) {
    std::ostringstream os;
    os << v;
    EXPECT_EQ(format_number(v), os.str());
  }
  for (const double v : random_doubles(5000)) {
    std::ostringstream os;
    os << v;
    ASSERT_EQ(format_number(v), os.str());
  }
  EXPECT_EQ(format_number(1.0 / 3.0), "0.333333");
  EXPECT_EQ(format_number(1e20), "1e+20");
}

}  // namespace
