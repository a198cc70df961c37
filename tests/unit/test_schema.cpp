// Key parsing: the same definitions serve job files, --set and command-line flags.
#include <gtest/gtest.h>

#include "kiln/job/schema.h"

using namespace kiln::job;

namespace {

// The value a key accepts, or a failure that says why it refused it.
Value accepted(const Parsed& p) {
  EXPECT_TRUE(p) << p.error;
  return p.value;
}
// Why a key refuses a value, or a failure if it accepts it.
std::string refused(const Parsed& p) {
  EXPECT_FALSE(p) << "accepted " << p.value.canonical();
  return p.error;
}

KeyDef size_key() {
  return {.name = "size", .type = ValueType::Size, .help = "size", .default_text = "512", .min = 1, .max = 65536};
}
KeyDef vec_key() {
  return {.name = "origin",
          .type = ValueType::Vector,
          .help = "origin",
          .default_text = "0",
          .min = -10,
          .max = 10,
          .max_len = 3};
}

}  // namespace

TEST(Schema, SizeAcceptsNAndWH) {
  Value v;
  v = accepted(parse_text(size_key(), "1024"));
  EXPECT_EQ(v.numbers, (std::vector<double>{1024, 1024}));
  v = accepted(parse_text(size_key(), "640,480"));
  EXPECT_EQ(v.numbers, (std::vector<double>{640, 480}));
  v = accepted(parse_text(size_key(), "640x480"));
  EXPECT_EQ(v.canonical(), "[640, 480]");
}

TEST(Schema, SizeRejectsZeroFractionsAndJunkWithTheRange) {
  Value v;
  std::string e = refused(parse_text(size_key(), "0"));
  EXPECT_NE(e.find("1..65536"), std::string::npos) << e;
  refused(parse_text(size_key(), "12.5"));
  refused(parse_text(size_key(), "1,2,3"));
  refused(parse_text(size_key(), "abc"));
  refused(parse_text(size_key(), ""));
}

TEST(Schema, VectorPadsAndKeepsDoublePrecision) {
  Value v;
  v = accepted(parse_text(vec_key(), "0.1,2"));
  EXPECT_EQ(v.numbers, (std::vector<double>{0.1, 2, 0}));
  EXPECT_EQ(v.canonical(), "[0.1, 2, 0]");
  refused(parse_text(vec_key(), "1,2,3,4"));
  refused(parse_text(vec_key(), "nan"));
  refused(parse_text(vec_key(), "11"));
}

TEST(Schema, VectorWithNaNPadRepeatsTheLast) {
  const KeyDef k{.name = "frequency",
                 .type = ValueType::Vector,
                 .default_text = "4",
                 .min = 0,
                 .max = 100,
                 .max_len = 2,
                 .pad = kRepeatLast};
  Value v;
  v = accepted(parse_text(k, "8"));
  EXPECT_EQ(v.numbers, (std::vector<double>{8, 8}));
}

// A colour is one value for all components or all of them: two of R, G, B is a slip.
TEST(Schema, VectorThatRepeatsTakesOneOrAll) {
  const KeyDef k{.name = "tint", .type = ValueType::Vector, .min = 0, .max = 1, .max_len = 3, .pad = kRepeatLast};
  EXPECT_EQ(accepted(parse_text(k, "0.5")).numbers, (std::vector<double>{0.5, 0.5, 0.5}));
  EXPECT_EQ(accepted(parse_text(k, "0.1,0.2,0.3")).numbers, (std::vector<double>{0.1, 0.2, 0.3}));
  EXPECT_EQ(refused(parse_text(k, "0.8,0.5")), "takes 1 number (for all) or 3 numbers (got 2)");
  EXPECT_EQ(k.allowed(), "1 or 3 numbers 0..1");
}

// A list on the command line may be written as in TOML, brackets and all.
TEST(Schema, ListsAcceptTheirTomlSpelling) {
  EXPECT_EQ(accepted(parse_text(vec_key(), "[1, 2]")).numbers, (std::vector<double>{1, 2, 0}));
  EXPECT_EQ(accepted(parse_text(size_key(), "[640, 480]")).numbers, (std::vector<double>{640, 480}));
  const KeyDef wrap{.name = "wrap", .type = ValueType::Words, .choices = {"repeat", "clamp"}, .max_len = 2};
  EXPECT_EQ(accepted(parse_text(wrap, "[\"repeat\", \"clamp\"]")).words, (std::vector<std::string>{"repeat", "clamp"}));
  refused(parse_text(vec_key(), "[1, 2"));
  const KeyDef fractal{.name = "fractal", .type = ValueType::Enum, .choices = {"fbm", "ridged"}};
  EXPECT_EQ(accepted(parse_text(fractal, "\"ridged\"")).text, "ridged");
}

TEST(Schema, EnumSuggestsTheNearestChoice) {
  const KeyDef k{
      .name = "fractal", .type = ValueType::Enum, .default_text = "fbm", .choices = {"fbm", "turbulence", "ridged"}};
  Value v;
  std::string e = refused(parse_text(k, "ridge"));
  EXPECT_NE(e.find("did you mean 'ridged'"), std::string::npos) << e;
}

TEST(Schema, SeedIsAWordOrAnInteger) {
  const KeyDef k{.name = "permutation",
                 .type = ValueType::WordOrInt,
                 .default_text = "reference",
                 .min = 0,
                 .max = 1e15,
                 .choices = {"reference"}};
  Value v;
  v = accepted(parse_text(k, "reference"));
  EXPECT_EQ(v.canonical(), "\"reference\"");
  v = accepted(parse_text(k, "42"));
  EXPECT_EQ(v.canonical(), "42");
  refused(parse_text(k, "-1"));
  refused(parse_text(k, "refrence"));
}

TEST(Schema, TomlValuesAreTypeChecked) {
  auto tbl = toml::parse("a = 3\nb = 2.5\nc = \"x\"\nd = [1, 2]\ne = nan\nf = true\n");
  Value v;
  const KeyDef integer{.name = "n", .type = ValueType::Int, .default_text = "1", .min = 1, .max = 10};
  v = accepted(parse_toml(integer, *tbl.get("a")));
  std::string e = refused(parse_toml(integer, *tbl.get("b")));
  EXPECT_NE(e.find("got a float"), std::string::npos) << e;
  refused(parse_toml(integer, *tbl.get("c")));
  v = accepted(parse_toml(size_key(), *tbl.get("d")));
  const KeyDef number{.name = "x", .type = ValueType::Number, .default_text = "1", .min = 0, .max = 10};
  e = refused(parse_toml(number, *tbl.get("e")));
  EXPECT_NE(e.find("finite"), std::string::npos) << e;
  const KeyDef flag{.name = "t", .type = ValueType::Bool, .default_text = "false"};
  v = accepted(parse_toml(flag, *tbl.get("f")));
  refused(parse_toml(flag, *tbl.get("a")));
}

TEST(Schema, NumbersCanonicaliseToRoundTripText) {
  const KeyDef number{.name = "x", .type = ValueType::Number, .default_text = "1", .min = -1e300, .max = 1e300};
  Value v;
  v = accepted(parse_text(number, "0.1"));
  EXPECT_EQ(v.canonical(), "0.1");
  v = accepted(parse_text(number, "16777216.25"));
  EXPECT_EQ(std::stod(v.canonical()), 16777216.25);
}

TEST(Schema, WordsTakeOnePerAxisAndRepeatTheLast) {
  const KeyDef k{.name = "wrap",
                 .type = ValueType::Words,
                 .default_text = "repeat",
                 .choices = {"repeat", "clamp", "mirror"},
                 .max_len = 2};
  Value v;
  v = accepted(parse_text(k, "clamp"));
  EXPECT_EQ(v.words, (std::vector<std::string>{"clamp", "clamp"}));
  v = accepted(parse_text(k, "repeat,mirror"));
  EXPECT_EQ(v.canonical(), "[\"repeat\", \"mirror\"]");
  std::string e = refused(parse_text(k, "repeat,clmp"));
  EXPECT_NE(e.find("did you mean 'clamp'"), std::string::npos) << e;
  refused(parse_text(k, "repeat,clamp,mirror"));
  auto tbl = toml::parse("w = [\"clamp\", \"repeat\"]\nbad = [1]\n");
  v = accepted(parse_toml(k, *tbl.get("w")));
  EXPECT_EQ(v.words, (std::vector<std::string>{"clamp", "repeat"}));
  refused(parse_toml(k, *tbl.get("bad")));
}
