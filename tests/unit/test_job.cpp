// Job files: positions in errors, suggestions, overrides, outputs, and the task graph.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "kiln/bakers/baker.h"
#include "kiln/job/graph.h"
#include "kiln/job/job.h"
#include "support/test_support.h"

using namespace kiln;
using namespace kiln::job;
namespace fs = std::filesystem;

namespace {

// A job file in a fresh folder of the test's scratch folder (removed when the test exits).
fs::path write_job(const std::string& text) {
  static int n = 0;
  fs::path dir = kiln::test::fresh_dir("job_" + std::to_string(n++));
  fs::path p = dir / "job.toml";
  std::ofstream(p) << text;
  return p;
}

// The noise schema plus a test-only kind with an input key, so graphs can be built.
std::vector<KindSchema> kinds() {
  auto k = bakers::all_schemas();
  KindSchema use;
  use.kind = "use";
  use.keys = {{"input", ValueType::Input, "an entry or a file", ""}};
  k.push_back(use);
  return k;
}

std::string error_of(const std::string& text, const ParseOptions& options = {}) {
  fs::path p = write_job(text);
  try {
    Job j = parse_job_file(p, kinds(), options);
    plan(j, {});
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::BadUsage);
    std::string msg = e.what();
    // Report positions relative to the file name, which is random.
    auto at = msg.find(p.string());
    if (at != std::string::npos) msg.replace(at, p.string().size(), "job.toml");
    return msg;
  }
  return "";
}

}  // namespace

TEST(Job, SyntaxErrorHasFileLineColumn) {
  std::string e = error_of("[bake.a]\nkind = \"noise\"\nsize = [1,\n");
  EXPECT_EQ(e.rfind("job.toml:", 0), 0u) << e;
  EXPECT_NE(e.find(": error: "), std::string::npos) << e;
}

TEST(Job, UnknownKeyNamesTheNearestValidKey) {
  std::string e = error_of("[bake.a]\nkind = \"noise\"\noctave = 3\noutput = \"a.exr\"\n");
  EXPECT_EQ(e.rfind("job.toml:3:1: error: unknown key 'octave'", 0), 0u) << e;
  EXPECT_NE(e.find("did you mean 'octaves'"), std::string::npos) << e;
}

TEST(Job, WrongTypeStatesWhatIsAllowedAtTheValue) {
  std::string e = error_of("[bake.a]\nkind = \"noise\"\noctaves = \"six\"\noutput = \"a.exr\"\n");
  EXPECT_EQ(e.rfind("job.toml:3:11: error: bake.a.octaves must be an integer 1..32 (got a string)", 0), 0u) << e;
}

TEST(Job, OutOfRangeValueStatesTheRange) {
  std::string e = error_of("[bake.a]\nkind = \"noise\"\nsize = [0, 64]\noutput = \"a.exr\"\n");
  EXPECT_NE(e.find("job.toml:3:8: error: bake.a.size must be N or W,H with integers 1..65536 (got 0)"),
            std::string::npos)
      << e;
}

TEST(Job, UnknownKindSuggestsOne) {
  std::string e = error_of("[bake.a]\nkind = \"nosie\"\n");
  EXPECT_NE(e.find("did you mean 'noise'"), std::string::npos) << e;
}

TEST(Job, MissingKindIsAnError) {
  std::string e = error_of("[bake.a]\nsize = 4\n");
  EXPECT_NE(e.find("job.toml:1:1: error: bake.a needs kind"), std::string::npos) << e;
}

TEST(Job, NonIntegerTilingPeriodIsRejectedAtTheKey) {
  std::string e = error_of(
      "[bake.a]\nkind = \"noise\"\nfrequency = 4\nlacunarity = 1.5\noctaves = 4\ntileable = true\n"
      "output = \"a.exr\"\n");
  // Periods 4, 6, 9 are whole; octave 3's 13.5 is not.
  EXPECT_NE(
      e.find("job.toml:6:12: error: bake.a.tileable needs an integer period at every octave, but octave 3 has 13.5"),
      std::string::npos)
      << e;
}

TEST(Job, OutputThatLeavesTheOutputFolderIsRefused) {
  std::string e = error_of("[bake.a]\nkind = \"noise\"\noutput = \"../a.exr\"\n");
  EXPECT_NE(e.find("leaves the output folder"), std::string::npos) << e;
  e = error_of("[bake.a]\nkind = \"noise\"\noutput = \"/tmp/a.exr\"\n");
  EXPECT_NE(e.find("leaves the output folder"), std::string::npos) << e;
  ParseOptions allow;
  allow.allow_outside = true;
  EXPECT_EQ(error_of("[bake.a]\nkind = \"noise\"\noutput = \"../a.exr\"\n", allow), "");
}

TEST(Job, TwoEntriesMayNotWriteOneFile) {
  std::string e =
      error_of("[bake.a]\nkind = \"noise\"\noutput = \"x.exr\"\n[bake.b]\nkind = \"noise\"\noutput = \"./x.exr\"\n");
  EXPECT_NE(e.find("which bake.a writes too"), std::string::npos) << e;
}

TEST(Job, TwoEntriesMayNotWriteOneFileThroughAPlaceholder) {
  // {face} against a literal face file: the faces are expanded before the check (they were not).
  std::string e = error_of(
      "[bake.a]\nkind = \"envmap\"\ninput = \"p.exr\"\nsize = 32\noutput = \"c_{face}.exr\"\n"
      "[bake.b]\nkind = \"noise\"\noutput = \"c_px.exr\"\n");
  EXPECT_EQ(e,
            "job.toml:8:10: error: bake.b.output writes c_px.exr, which bake.a writes too (its output = "
            "\"c_{face}.exr\"): give one of them another name");
  // {frame} (the last step, 4 digits) against a literal frame, the placeholder's entry second.
  e = error_of(
      "[bake.b]\nkind = \"noise\"\noutput = \"f_1000.exr\"\n"
      "[bake.a]\nkind = \"rd\"\nsize = 16\nsteps = 1000\nevery = 500\noutput = \"f_{frame}.exr\"\n");
  EXPECT_NE(e.find("bake.a.output writes f_1000.exr, which bake.b writes too (its output = \"f_1000.exr\")"),
            std::string::npos)
      << e;
  // A frame before the last, and a folder spelled two ways.
  e = error_of(
      "[bake.a]\nkind = \"rd\"\nsize = 16\nsteps = 1000\nevery = 500\noutput = \"sub/f_{frame}.exr\"\n"
      "[bake.b]\nkind = \"noise\"\noutput = \"sub/../sub/./f_0500.exr\"\n");
  EXPECT_NE(e.find("bake.b.output writes f_0500.exr, which bake.a writes too"), std::string::npos) << e;
  // Frames that do not meet are fine: f_0250.exr is no frame of steps 1000 every 500.
  EXPECT_EQ(error_of("[bake.a]\nkind = \"rd\"\nsize = 16\nsteps = 1000\nevery = 500\noutput = \"f_{frame}.exr\"\n"
                     "[bake.b]\nkind = \"noise\"\noutput = \"f_0250.exr\"\n"),
            "");
}

TEST(Job, DefaultsJobTableEntryAndOverridesStackInThatOrder) {
  fs::path p = write_job(
      "[job]\noutput_dir = \"out\"\nformat = \"half\"\n[bake.a]\nkind = \"noise\"\noctaves = 2\noutput = \"a.exr\"\n"
      "[bake.b]\nkind = \"noise\"\nformat = \"float\"\noutput = \"b.exr\"\n");
  ParseOptions o;
  o.overrides.push_back(parse_override("a.octaves=5"));
  Job j = parse_job_file(p, kinds(), o);
  const Entry& a = *j.find("a");
  EXPECT_EQ(a.integer("octaves"), 5);
  EXPECT_EQ(a.setting("octaves").origin, "--set a.octaves=5");
  EXPECT_EQ(a.text("format"), "half");  // from [job]
  EXPECT_EQ(j.find("b")->text("format"), "float");
  EXPECT_EQ(a.number("gain"), 0.5);  // schema default
  EXPECT_EQ(j.output_path(a), (p.parent_path() / "out" / "a.exr").lexically_normal());
  EXPECT_NE(a.keys_text().find("octaves = 5\n"), std::string::npos);
  EXPECT_NE(a.keys_hash(), j.find("b")->keys_hash());
}

TEST(Job, EntriesKeepFileOrderAndTheFirstErrorInTheFileIsReported) {
  fs::path p = write_job(
      "[bake.zeta]\nkind = \"noise\"\noutput = \"z.exr\"\n[bake.alpha]\nkind = \"noise\"\noutput = \"a.exr\"\n");
  Job j = parse_job_file(p, kinds(), {});
  ASSERT_EQ(j.entries.size(), 2u);
  EXPECT_EQ(j.entries[0].name, "zeta");
  EXPECT_EQ(j.entries[1].name, "alpha");
  std::string e = error_of("[bake.a]\nkind = \"noise\"\nzz = 1\naa = 2\n");
  EXPECT_NE(e.find("unknown key 'zz'"), std::string::npos) << e;
}

TEST(Job, OverridesAreCheckedLikeFileKeys) {
  fs::path p = write_job("[bake.a]\nkind = \"noise\"\noutput = \"a.exr\"\n");
  auto fails = [&](const std::string& set, const std::string& want) {
    ParseOptions o;
    try {
      o.overrides.push_back(parse_override(set));
      parse_job_file(p, kinds(), o);
      ADD_FAILURE() << set << " was accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ExitCode::BadUsage);
      EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << e.what();
    }
  };
  fails("a.octaves=0", "--set a.octaves=0: must be an integer 1..32 (got 0)");
  fails("b.octaves=2", "has no entry 'b'");
  fails("a.octavs=2", "did you mean 'octaves'");
  fails("nonsense", "expected NAME.KEY=VALUE");
}

TEST(Graph, TargetsBakeOnlyTheirClosureInDependencyOrder) {
  fs::path p = write_job(
      "[bake.n]\nkind = \"noise\"\n"
      "[bake.x]\nkind = \"use\"\ninput = \"n\"\noutput = \"x.exr\"\n"
      "[bake.y]\nkind = \"use\"\ninput = \"x\"\noutput = \"y.exr\"\n"
      "[bake.z]\nkind = \"noise\"\noutput = \"z.exr\"\n");
  Job j = parse_job_file(p, kinds(), {});
  Plan all = plan(j, {});
  EXPECT_EQ(all.order, (std::vector<std::size_t>{0, 1, 2, 3}));
  Plan only_x = plan(j, {"x"});
  EXPECT_EQ(only_x.order, (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(only_x.skipped.size(), 2u);
  Plan only_z = plan(j, {"z"});
  EXPECT_EQ(only_z.order, (std::vector<std::size_t>{3}));
}

TEST(Graph, AnIntermediateNobodyUsesIsSkipped) {
  fs::path p = write_job("[bake.n]\nkind = \"noise\"\n[bake.z]\nkind = \"noise\"\noutput = \"z.exr\"\n");
  Plan all = plan(parse_job_file(p, kinds(), {}), {});
  EXPECT_EQ(all.order, (std::vector<std::size_t>{1}));
  ASSERT_EQ(all.skipped.size(), 1u);
  EXPECT_NE(all.skipped[0].find("intermediate"), std::string::npos);
}

TEST(Graph, CyclesAreReportedWithTheirPath) {
  std::string e = error_of(
      "[bake.a]\nkind = \"use\"\ninput = \"b\"\noutput = \"a.exr\"\n"
      "[bake.b]\nkind = \"use\"\ninput = \"c\"\n"
      "[bake.c]\nkind = \"use\"\ninput = \"a\"\n");
  EXPECT_NE(e.find("job.toml:3:9: error: dependency cycle: a -> b -> c -> a"), std::string::npos) << e;
}

TEST(Graph, UnknownTargetSuggestsAnEntry) {
  fs::path p = write_job("[bake.ground]\nkind = \"noise\"\noutput = \"g.exr\"\n");
  try {
    plan(parse_job_file(p, kinds(), {}), {"grund"});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("did you mean 'ground'"), std::string::npos) << e.what();
  }
}
