// The planner without a device: what a bake would do with each entry and why, the recipes it
// compares, depfiles and shards. Outputs are EXRs written here with the recipe a bake would stamp.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>

#include "kiln/bakers/baker.h"
#include "kiln/core/hash.h"
#include "kiln/core/version.h"
#include "kiln/io/exr.h"
#include "kiln/kiln.h"
#include "kiln/plan/depfile.h"
#include "kiln/plan/output_log.h"
#include "kiln/plan/planner.h"
#include "kiln/plan/recipe.h"
#include "kiln/plan/shard.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using kiln::plan::Action;

namespace {

const std::string kDevice = "test device";

const char* kJob = R"(
[job]
output_dir = "out"

[bake.height]
kind = "noise"
size = 8
output = "height.exr"

[bake.normals]
kind = "bump"
input = "height"
map = "normal"
output = "normals.exr"

[bake.hidden]
kind = "noise"
size = 8

[bake.from_file]
kind = "bump"
input = "h.exr"
output = "from_file.exr"

[bake.faces]
kind = "envmap"
input = "pano.exr"
output = "cube_{face}.exr"

[bake.slope]
kind = "bump"
input = "from_file"
output = "slope.exr"
)";

kiln::io::Image flat(int w, int h) {
  kiln::io::Image img;
  img.width = w;
  img.height = h;
  img.channels = {"Y"};
  img.pixels.assign(std::size_t(w) * h, 0.5f);
  return img;
}

struct Fixture {
  fs::path dir = kiln::test::fresh_dir("plan");
  Fixture() {
    std::ofstream(dir / "job.toml") << kJob;
    kiln::io::write_exr(dir / "h.exr", flat(8, 8), {});
    kiln::io::write_exr(dir / "pano.exr", flat(16, 8), {});
  }
  kiln::job::Job load(const std::vector<kiln::job::Override>& overrides = {}) const {
    kiln::job::ParseOptions options;
    options.overrides = overrides;
    return kiln::load_job(dir / "job.toml", options);
  }
  // Writes every output of `name` as a bake would: an EXR carrying the entry's stamped recipe,
  // recorded in its folder's log.
  void write_current(const kiln::job::Job& job, const std::string& name) const {
    const auto& e = *job.find(name);
    const std::string recipe = kiln::plan::stamped_recipe(job, e, kDevice);
    kiln::io::ExrOptions exr;
    exr.attributes = {{"kiln:recipe", recipe}, {"kiln:recipeHash", kiln::hash_hex(recipe)}};
    for (const auto& f : kiln::job::entry_files(job, e, kiln::bakers::output_parts(e)).all()) {
      kiln::io::write_exr(f, flat(4, 4), exr);
      kiln::plan::record_output(f);
    }
  }
};

const kiln::plan::PlannedTask& task(const std::vector<kiln::plan::PlannedTask>& tasks, const std::string& name) {
  for (const auto& t : tasks)
    if (t.name == name) return t;
  throw std::runtime_error("no task " + name);
}

}  // namespace

TEST(Plan, MissingOutputsAreBakedAndNamed) {
  Fixture f;
  const auto job = f.load();
  const auto tasks = kiln::plan::plan_tasks(job, {}, {}, kDevice);
  EXPECT_EQ(task(tasks, "height").action, Action::Bake);
  EXPECT_EQ(task(tasks, "height").reason, "missing " + (f.dir / "out/height.exr").string());
  EXPECT_EQ(task(tasks, "hidden").action, Action::NotNeeded);
  EXPECT_EQ(task(tasks, "hidden").reason, "intermediate (no output) that nothing uses");
  // Six faces: one file per {face}, in GL order.
  const auto& faces = task(tasks, "faces").outputs;
  ASSERT_EQ(faces.size(), 6u);
  EXPECT_EQ(faces[0], (f.dir / "out/cube_px.exr").string());
  EXPECT_EQ(faces[5], (f.dir / "out/cube_nz.exr").string());
}

TEST(Plan, CurrentOutputsAreUpToDateAndEachChangeSaysWhat) {
  Fixture f;
  const auto job = f.load();
  for (const char* name : {"height", "normals", "from_file", "faces", "slope"}) f.write_current(job, name);
  for (const auto& t : kiln::plan::plan_tasks(job, {}, {}, kDevice)) {
    if (t.name == "hidden") continue;
    EXPECT_EQ(t.action, Action::UpToDate) << t.name << ": " << t.reason;
  }
  // A key of its own, a key of the entry it uses, its input file, and the device.
  auto changed = kiln::plan::plan_tasks(f.load({kiln::job::parse_override("normals.height_scale=2")}), {}, {}, kDevice);
  EXPECT_EQ(task(changed, "normals").reason, "key height_scale changed");
  changed = kiln::plan::plan_tasks(f.load({kiln::job::parse_override("height.octaves=2")}), {}, {}, kDevice);
  EXPECT_EQ(task(changed, "height").reason, "key octaves changed");
  EXPECT_EQ(task(changed, "normals").reason, "entry height changed");
  kiln::io::write_exr(f.dir / "h.exr", flat(8, 9), {});
  changed = kiln::plan::plan_tasks(job, {}, {}, kDevice);
  EXPECT_EQ(task(changed, "from_file").reason, "input h.exr changed");  // by its name
  changed = kiln::plan::plan_tasks(job, {}, {}, "another device");
  EXPECT_EQ(task(changed, "height").reason, "kiln's version or device changed");
  // -f bakes what is current.
  kiln::plan::PlanOptions force;
  force.force = true;
  EXPECT_EQ(task(kiln::plan::plan_tasks(job, {}, force, kDevice), "height").reason, "forced");
}

TEST(Plan, AnUpToDateInputOfABakedEntryIsBakedInMemoryOnly) {
  Fixture f;
  const auto job = f.load();
  f.write_current(job, "from_file");
  const auto tasks = kiln::plan::plan_tasks(job, {}, {}, kDevice);
  const auto& input = task(tasks, "from_file");
  EXPECT_EQ(input.action, Action::Bake);
  EXPECT_TRUE(input.for_others);
  EXPECT_EQ(input.reason, "up to date on disk; baked in memory for bake.slope");
  // Not a target itself: needed only for one.
  const auto only = kiln::plan::plan_tasks(job, {"slope"}, {}, kDevice);
  EXPECT_EQ(task(only, "from_file").reason, "baked in memory for bake.slope");
  EXPECT_EQ(task(only, "height").action, Action::NotNeeded);
  EXPECT_EQ(task(only, "height").reason, "not needed by the targets");
}

TEST(Plan, AnInputItsUserEvaluatesItselfIsFusedNotBaked) {
  Fixture f;
  const auto job = f.load();
  // The bump map of a noise entry evaluates the noise's analytic gradient in its own pass.
  const auto only = kiln::plan::plan_tasks(job, {"normals"}, {}, kDevice);
  EXPECT_EQ(task(only, "height").action, Action::Fused);
  EXPECT_EQ(task(only, "height").reason, "bake.normals evaluates it in its own pass");
  // An entry that is wanted for its own outputs is baked or up to date on its own account.
  f.write_current(job, "height");
  EXPECT_EQ(task(kiln::plan::plan_tasks(job, {}, {}, kDevice), "height").action, Action::UpToDate);
}

TEST(Plan, ShardsTakeTheOutputsInTurnAndNeedTheirInputs) {
  Fixture f;
  const auto job = f.load();
  kiln::plan::PlanOptions second;
  second.shard = 1;
  second.shards = 3;
  const auto tasks = kiln::plan::plan_tasks(job, {}, second, kDevice);
  // Entries with outputs in file order: height 0, normals 1, from_file 2, faces 0, slope 1.
  EXPECT_EQ(task(tasks, "height").shard, 0);
  EXPECT_EQ(task(tasks, "normals").shard, 1);
  EXPECT_EQ(task(tasks, "faces").action, Action::OtherShard);
  EXPECT_EQ(task(tasks, "faces").reason, "shard 0 of 3 writes it");
  EXPECT_EQ(task(tasks, "slope").action, Action::Bake);
  // Shard 2 writes from_file; shard 1 bakes it in memory for slope.
  EXPECT_EQ(task(tasks, "from_file").action, Action::Bake);
  EXPECT_TRUE(task(tasks, "from_file").for_others);
  EXPECT_EQ(task(tasks, "height").action, Action::OtherShard);  // normals evaluates it itself
}

TEST(Plan, RecipesNameInputFilesByNameAndContentAndOutputsByForm) {
  Fixture f;
  const auto job = f.load();
  const std::string recipe = kiln::plan::stamped_recipe(job, *job.find("from_file"), kDevice);
  EXPECT_NE(recipe.find("[bake.from_file]\nkind = \"bump\"\n"), std::string::npos) << recipe;
  // No folders and no output name: the same recipe (and bytes) wherever kiln runs and writes.
  EXPECT_NE(recipe.find("input = \"h.exr\"\n"), std::string::npos) << recipe;
  EXPECT_NE(recipe.find("output = \".exr\"\n"), std::string::npos) << recipe;
  EXPECT_NE(recipe.find("# bake.from_file.input h.exr: xxh3-128 " + kiln::hash_file((f.dir / "h.exr").string())),
            std::string::npos)
      << recipe;
  EXPECT_NE(recipe.find(std::string("# kiln ") + kiln::kVersion + " on test device"), std::string::npos) << recipe;
}

TEST(Plan, RecipesDoNotDependOnWhereKilnRunsOrHowPathsAreTyped) {
  Fixture f;
  // One-shot jobs resolve paths against the working directory: the same output and input typed
  // from two folders have one recipe.
  const fs::path sub = f.dir / "sub";
  fs::create_directories(sub);
  auto recipe_from = [&](const fs::path& cwd, const std::string& input, const std::string& output,
                         const std::string& kind = "bump") {
    const fs::path previous = fs::current_path();
    fs::current_path(cwd);
    const auto job = kiln::oneshot_job(kind, {{"input", input}}, output);
    const std::string recipe = kiln::plan::stamped_recipe(job, job.entries[0], kDevice);
    fs::current_path(previous);
    return recipe;
  };
  EXPECT_EQ(recipe_from(f.dir, "h.exr", "d.exr"), recipe_from(sub, "../h.exr", "../d.exr"));
  EXPECT_NE(recipe_from(f.dir, "h.exr", "d.exr"), recipe_from(f.dir, "pano.exr", "d.exr"));
  // Nor on the output's name or folder; but on its form, which can choose what is made (an
  // envmap's {face}: six face files).
  EXPECT_EQ(recipe_from(f.dir, "h.exr", "d.exr"), recipe_from(f.dir, "h.exr", "sub/other.exr"));
  EXPECT_NE(recipe_from(f.dir, "pano.exr", "c.exr", "envmap"),
            recipe_from(f.dir, "pano.exr", "c_{face}.exr", "envmap"));
}

TEST(Plan, DepfilesListTheShardsOutputsThenTheJobAndItsInputs) {
  Fixture f;
  const auto job = f.load();
  const auto tasks = kiln::plan::plan_tasks(job, {"from_file"}, {}, kDevice);
  // As a build tool in the job's folder names them (Ninja compares them as written), and from
  // elsewhere by absolute paths.
  EXPECT_EQ(kiln::plan::depfile_text(job, tasks, 0, f.dir), "out/from_file.exr: job.toml h.exr\n");
  EXPECT_EQ(kiln::plan::depfile_text(job, tasks, 0, f.dir / "out"),
            "from_file.exr: " + (f.dir / "job.toml").string() + " " + (f.dir / "h.exr").string() + "\n");
  EXPECT_EQ(kiln::plan::make_escaped("a b#c$d"), "a\\ b\\#c$$d");
}

TEST(Plan, ShardsParseAndComeFromBatchEngines) {
  EXPECT_EQ(kiln::plan::parse_shard("2/8", 0), std::make_pair(2, 8));
  EXPECT_EQ(kiln::plan::parse_shard("", 0), std::make_pair(0, 1));
  for (const char* bad : {"8/8", "-1/2", "1/0", "x/2", "1/2/3"})
    EXPECT_THROW(kiln::plan::parse_shard(bad, 0), kiln::Error) << bad;
  ::setenv("SLURM_ARRAY_TASK_ID", "7", 1);
  ::setenv("SLURM_ARRAY_TASK_COUNT", "4", 1);
  ::setenv("SLURM_ARRAY_TASK_MIN", "5", 1);
  EXPECT_EQ(kiln::plan::shard_from_environment(0), std::make_pair(2, 4));
  ::unsetenv("SLURM_ARRAY_TASK_ID");
  ::setenv("CI_NODE_INDEX", "1", 1);  // GitLab counts from 1
  ::setenv("CI_NODE_TOTAL", "3", 1);
  EXPECT_EQ(kiln::plan::shard_from_environment(0), std::make_pair(0, 3));
  ::unsetenv("CI_NODE_INDEX");
  EXPECT_THROW(kiln::plan::shard_from_environment(0), kiln::Error);
}

TEST(Plan, PlaceholdersAreReplacedInOnePlace) {
  kiln::job::OutputPart part{{{kiln::job::kFacePlaceholder, "px"}, {kiln::job::kMipPlaceholder, "3"}}};
  EXPECT_EQ(kiln::job::substitute("env_{face}_{mip}.exr", part), "env_px_3.exr");
  EXPECT_EQ(kiln::job::substitute("plain.exr", part), "plain.exr");
  EXPECT_TRUE(kiln::job::holds_placeholder("rd/{frame}.exr"));
  EXPECT_FALSE(kiln::job::holds_placeholder("rd/frame.exr"));
}
