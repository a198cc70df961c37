// Keys bound to settings members (job::SettingsKeys): each key's value reaches its member with the
// type the member has, optional keys stay empty where not given, groups bind to a base, and a key
// bound to a member that cannot hold its type is refused when the keys are declared.
#include <gtest/gtest.h>

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "kiln/bakers/bump/bump.h"
#include "kiln/bakers/noise/noise.h"
#include "kiln/job/job.h"
#include "kiln/job/settings_keys.h"

using namespace kiln;
using namespace kiln::job;

namespace {

enum class Shade { Flat, Smooth };
const EnumTable<Shade>& shades() {
  static const EnumTable<Shade> table = {{"flat", Shade::Flat}, {"smooth", Shade::Smooth}};
  return table;
}

struct Group {
  double scale = 1;
};
struct Settings : Group {
  int count = 0;
  bool on = false;
  std::string name;
  Shade shade = Shade::Flat;
  std::array<Shade, 2> per_axis{};
  int width = 0, height = 0;
  std::array<double, 3> point{};
  std::optional<double> limit;
  std::optional<Shade> optional_shade;
  std::vector<double> list;
  int seed_twice = 0;
};

int twice(const Value& v) { return 2 * int(v.numbers.at(0)); }

SettingsKeys<Settings> settings_keys() {
  SettingsKeys<Group> group;
  group.bind(&Group::scale, {.name = "scale", .type = ValueType::Number, .default_text = "1.5"});
  SettingsKeys<Settings> k;
  k.include(group)
      .bind(&Settings::count, {.name = "count", .type = ValueType::Int, .default_text = "3", .min = 0, .max = 10})
      .bind(&Settings::on, {.name = "on", .type = ValueType::Bool, .default_text = "false"})
      .bind(&Settings::name, {.name = "name", .type = ValueType::String, .default_text = "x"})
      .bind(&Settings::shade, shades(), {.name = "shade", .type = ValueType::Enum, .default_text = "flat"})
      .bind(&Settings::per_axis, shades(),
            {.name = "per_axis", .type = ValueType::Words, .default_text = "flat", .max_len = 2})
      .bind(&Settings::width, &Settings::height,
            {.name = "size", .type = ValueType::Size, .default_text = "4", .min = 1, .max = 100})
      .bind(&Settings::point, {.name = "point",
                               .type = ValueType::Vector,
                               .default_text = "0",
                               .min = -10,
                               .max = 10,
                               .max_len = 3,
                               .pad = kRepeatLast})
      .bind(&Settings::limit, {.name = "limit", .type = ValueType::Number})
      .bind(&Settings::optional_shade, shades(), {.name = "optional_shade", .type = ValueType::Enum})
      .bind(&Settings::list,
            {.name = "list", .type = ValueType::Vector, .min = 0, .max = 100, .max_len = 8, .pad = kUnpadded})
      .bind(&Settings::seed_twice, {.name = "seed", .type = ValueType::Int, .default_text = "0", .min = 0, .max = 99},
            twice);
  return k;
}

// The one entry of a job of kind "t" whose entry holds `body`.
Settings read(const std::string& body) {
  static const SettingsKeys<Settings> keys = settings_keys();
  KindSchema kind;
  kind.kind = "t";
  kind.keys = keys.defs();
  const Job job = parse_job_text("[bake.a]\nkind = \"t\"\n" + body, "job.toml", {kind}, {});
  return keys.read(job.entries.at(0));
}

}  // namespace

TEST(SettingsKeys, DefaultsReachTheirMembers) {
  const Settings s = read("");
  EXPECT_EQ(s.scale, 1.5);  // through the group's base
  EXPECT_EQ(s.count, 3);
  EXPECT_FALSE(s.on);
  EXPECT_EQ(s.name, "x");
  EXPECT_EQ(s.shade, Shade::Flat);
  EXPECT_EQ(s.per_axis[1], Shade::Flat);
  EXPECT_EQ(s.width, 4);
  EXPECT_EQ(s.height, 4);                                // a Size of one number is square
  EXPECT_EQ(s.point, (std::array<double, 3>{0, 0, 0}));  // one number for all
  EXPECT_FALSE(s.limit.has_value());                     // optional keys not given stay empty
  EXPECT_FALSE(s.optional_shade.has_value());
  EXPECT_TRUE(s.list.empty());
}

TEST(SettingsKeys, GivenValuesReachTheirMembersWithTheirTypes) {
  const Settings s = read(
      "scale = -2\ncount = 7\non = true\nname = \"y\"\nshade = \"smooth\"\nper_axis = [\"smooth\", \"flat\"]\n"
      "size = [5, 6]\npoint = [1, 2, 4]\nlimit = 0.25\noptional_shade = \"smooth\"\nlist = [3, 1, 2]\nseed = 21\n");
  EXPECT_EQ(s.scale, -2.0);
  EXPECT_EQ(s.count, 7);
  EXPECT_TRUE(s.on);
  EXPECT_EQ(s.name, "y");
  EXPECT_EQ(s.shade, Shade::Smooth);
  EXPECT_EQ(s.per_axis[0], Shade::Smooth);
  EXPECT_EQ(s.per_axis[1], Shade::Flat);
  EXPECT_EQ(s.width, 5);
  EXPECT_EQ(s.height, 6);
  EXPECT_EQ(s.point, (std::array<double, 3>{1, 2, 4}));
  ASSERT_TRUE(s.limit.has_value());
  EXPECT_EQ(*s.limit, 0.25);
  EXPECT_EQ(s.optional_shade, Shade::Smooth);
  EXPECT_EQ(s.list, (std::vector<double>{3, 1, 2}));
  EXPECT_EQ(s.seed_twice, 42);  // through its conversion
}

TEST(SettingsKeys, AnEnumsChoicesAreItsTablesWords) {
  const SettingsKeys<Settings> keys = settings_keys();
  for (const KeyDef& d : keys.defs())
    if (d.name == "shade" || d.name == "per_axis" || d.name == "optional_shade") {
      EXPECT_EQ(d.choices, (std::vector<std::string>{"flat", "smooth"})) << d.name;
    }
}

TEST(SettingsKeys, AMemberThatCannotHoldTheKeysTypeIsRefused) {
  SettingsKeys<Settings> k;
  EXPECT_THROW(k.bind(&Settings::count, {.name = "count", .type = ValueType::Number}), Error);  // int <- real
  EXPECT_THROW(k.bind(&Settings::name, {.name = "name", .type = ValueType::Int}), Error);
  EXPECT_THROW(k.bind(&Settings::on, {.name = "on", .type = ValueType::String}), Error);
  EXPECT_THROW(k.bind(&Settings::point, {.name = "point", .type = ValueType::Vector, .max_len = 2}), Error);  // 3 <- 2
  EXPECT_THROW(k.bind(&Settings::shade, shades(), {.name = "shade", .type = ValueType::String}), Error);
  EXPECT_TRUE(k.defs().empty());
}

// The bakers' keys read through their settings give what the key words say (a spot check of the
// tables that turn words into flags, which a swapped row would break silently).
TEST(SettingsKeys, BakersReadWordsAsTheirTablesSay) {
  const auto schemas = bakers::all_schemas();
  const Job job = parse_job_text(
      "[bake.n]\nkind = \"noise\"\nsize = [8, 4]\nfrequency = [2, 3]\npermutation = 7\n"
      "[bake.b]\nkind = \"bump\"\ninput = \"n\"\nnormals = \"blinn\"\ngreen = \"dx\"\nencoding = \"unorm\"\n"
      "map = \"normal\"\nwrap = [\"clamp\", \"mirror\"]\ntile_size = [2, 3]\n",
      "job.toml", schemas, {});
  const bakers::NoiseSettings n = bakers::noise_settings(*job.find("n"));
  EXPECT_EQ(n.width, 8);
  EXPECT_EQ(n.height, 4);
  EXPECT_EQ(n.frequency_y, 3.0);
  EXPECT_EQ(n.warp_frequency_y, 3.0);  // warp_frequency defaults to frequency
  EXPECT_EQ(n.permutation, bakers::seeded_permutation(7));
  const bakers::BumpSettings b = bakers::bump_settings(*job.find("b"));
  EXPECT_FALSE(b.exact);
  EXPECT_FALSE(b.green_up);
  EXPECT_TRUE(b.unorm);
  EXPECT_EQ(b.wrap[0], bakers::Wrap::Clamp);
  EXPECT_EQ(b.wrap[1], bakers::Wrap::Mirror);
  EXPECT_EQ(b.tile_size[1], 3.0);
}
