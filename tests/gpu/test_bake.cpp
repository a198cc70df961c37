// Whole bakes through Session::bake: files, headers, determinism, targets, budget.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>

#include "gpu_environment.h"
#include "kiln/core/hash.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "kiln/io/images.h"
#include "kiln/plan/recipe.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using kiln::test::fresh_dir;

namespace {

std::string bytes_of(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

kiln::job::Job job_in(const fs::path& dir, const std::string& text) {
  std::ofstream(dir / "job.toml") << text;
  return kiln::load_job(dir / "job.toml", {});
}

}  // namespace

TEST(Bake, SameJobTwiceGivesByteIdenticalFiles) {
  fs::path dir = fresh_dir("determinism");
  const std::string text =
      "[bake.a]\nkind = \"noise\"\nsize = 200\noctaves = 5\nderivatives = true\noutput = \"a.exr\"\n";
  auto job = job_in(dir, text);
  test_session().bake(job, {});
  std::string first = bytes_of(dir / "a.exr");
  fs::remove(dir / "a.exr");
  test_session().bake(job, {});
  EXPECT_FALSE(first.empty());
  EXPECT_EQ(first, bytes_of(dir / "a.exr"));
}

TEST(Bake, HeaderCarriesVersionRecipeAndItsHash) {
  fs::path dir = fresh_dir("header");
  auto job = job_in(dir, "[bake.a]\nkind = \"noise\"\nsize = 32\noctaves = 2\noutput = \"a.exr\"\n");
  test_session().bake(job, {});
  auto attrs = kiln::io::read_exr_string_attributes(dir / "a.exr");
  std::map<std::string, std::string> m(attrs.begin(), attrs.end());
  ASSERT_TRUE(m.count("kiln:recipe"));
  EXPECT_NE(m["kiln:recipe"].find("octaves = 2\n"), std::string::npos);
  EXPECT_NE(m["kiln:recipe"].find("gain = 0.5\n"), std::string::npos);  // defaults are written out
  // the entry's recipe, then the kiln and device that baked it; the hash covers all of it
  EXPECT_EQ(m["kiln:recipe"].rfind(kiln::plan::entry_recipe(job, job.entries[0]), 0), 0u);
  EXPECT_NE(m["kiln:recipe"].find("\noutput = \".exr\"\n"), std::string::npos);  // its form, not its name
  EXPECT_NE(m["kiln:recipe"].find(kiln::concat("# kiln ", m["kiln:version"], " on ", m["kiln:device"], "\n")),
            std::string::npos);
  EXPECT_EQ(m["kiln:recipeHash"], kiln::hash_hex(m["kiln:recipe"]));
  EXPECT_FALSE(m["kiln:version"].empty());
  EXPECT_NE(m["kiln:axes"].find("downwards"), std::string::npos);
}

TEST(Bake, WrittenFileReadsBackAsTheComputedImage) {
  fs::path dir = fresh_dir("readback");
  auto job =
      job_in(dir,
             "[bake.f]\nkind = \"noise\"\nsize = 64\noutput = \"f.exr\"\n"
             "[bake.h]\nkind = \"noise\"\nsize = 64\nformat = \"half\"\ncompression = \"piz\"\noutput = \"h.exr\"\n");
  test_session().bake(job, {});
  auto expect = test_session().compute(job, "f");
  auto f = kiln::io::read_image(dir / "f.exr");
  auto h = kiln::io::read_image(dir / "h.exr");
  EXPECT_EQ(f.pixels, expect.pixels);
  ASSERT_EQ(h.pixels.size(), expect.pixels.size());
  for (std::size_t k = 0; k < h.pixels.size(); ++k)  // half keeps 11 significant bits
    EXPECT_NEAR(h.pixels[k], expect.pixels[k], std::fabs(expect.pixels[k]) * 4.9e-4 + 6e-8);
}

TEST(Bake, TargetsBakeOnlyWhatTheyNeedAndTheReportSaysSo) {
  fs::path dir = fresh_dir("targets");
  auto job = job_in(dir,
                    "[bake.a]\nkind = \"noise\"\nsize = 16\noutput = \"a.exr\"\n"
                    "[bake.b]\nkind = \"noise\"\nsize = 16\noutput = \"b.exr\"\n"
                    "[bake.c]\nkind = \"noise\"\nsize = 16\n");
  auto report = test_session().bake(job, {"b"});
  ASSERT_EQ(report.tasks.size(), 3u);
  EXPECT_EQ(report.tasks[0].status, kiln::TaskStatus::Skipped);
  EXPECT_EQ(report.tasks[1].status, kiln::TaskStatus::Baked);
  EXPECT_EQ(report.tasks[2].status, kiln::TaskStatus::Skipped);
  EXPECT_FALSE(fs::exists(dir / "a.exr"));
  EXPECT_TRUE(fs::exists(dir / "b.exr"));
  std::string json = report.to_json();
  EXPECT_NE(json.find("\"name\": \"a\", \"kind\": \"noise\", \"status\": \"skipped\""), std::string::npos) << json;
}

TEST(Bake, OverBudgetIsRefusedBeforeAnythingIsWritten) {
  fs::path dir = fresh_dir("budget");
  auto job = job_in(dir, "[bake.a]\nkind = \"noise\"\nsize = 1024\noutput = \"a.exr\"\n");
  kiln::SessionOptions o;
  o.device.validation = true;
  o.device.memory_budget = 1 << 20;
  o.log.level = kiln::Verbosity::Quiet;
  kiln::Session small(o);
  try {
    small.bake(job, {});
    FAIL() << "a 4 MiB bake fit a 1 MiB budget";
  } catch (const kiln::Error& e) {
    EXPECT_EQ(e.code(), kiln::ExitCode::Unsupported);
    EXPECT_NE(std::string(e.what()).find("memory budget"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::is_empty(dir / "") || !fs::exists(dir / "a.exr"));
  EXPECT_FALSE(fs::exists(dir / "a.exr"));
  EXPECT_TRUE(small.gpu().validation_messages().empty());
}

// An intermediate (no output) feeds its consumer from memory. Two chained bump maps of
// h = u^2 / 2 differentiate twice: d/du (dD/du) = 1 everywhere, edges included (clamped
// one-sided stencils are exact on polynomials of their order).
TEST(Bake, IntermediatesFeedTheirConsumersFromMemory) {
  fs::path dir = fresh_dir("chain");
  kiln::io::Image h;
  h.width = 64;
  h.height = 16;
  h.channels = {"Y"};
  h.pixels.resize(64 * 16);
  for (int j = 0; j < 16; ++j)
    for (int i = 0; i < 64; ++i) {
      double u = (i + 0.5) / 64;
      h.at(i, j, 0) = float(0.5 * u * u);
    }
  kiln::io::write_exr(dir / "h.exr", h, {});
  auto job = job_in(dir,
                    "[bake.slope]\nkind = \"bump\"\ninput = \"h.exr\"\nwrap = \"clamp\"\n"
                    "[bake.curvature]\nkind = \"bump\"\ninput = \"slope\"\nwrap = \"clamp\"\noutput = \"c.exr\"\n");
  auto report = test_session().bake(job, {});
  EXPECT_EQ(report.tasks[0].status, kiln::TaskStatus::InMemory);  // an intermediate: nothing of it written
  EXPECT_TRUE(report.tasks[0].outputs.empty());
  auto c = kiln::io::read_image(dir / "c.exr");
  for (int j = 0; j < 16; ++j)
    for (int i = 0; i < 64; ++i) ASSERT_NEAR(c.at(i, j, 0), 1.0, 1e-4) << i;  // float heights (ulp 6e-8) x 64^2
  EXPECT_EQ(std::vector<std::string>({"c.exr", "h.exr", "job.toml"}), [&] {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().filename() != ".kiln_log") names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }());
}

// The header's recipe covers what made the output: the entries it uses and the content of the
// files it reads. A changed input file changes the recipe hash; the same one does not.
TEST(Bake, RecipeCoversInputEntriesAndFileContents) {
  fs::path dir = fresh_dir("recipe");
  kiln::io::Image h;
  h.width = h.height = 16;
  h.channels = {"Y"};
  h.pixels.assign(256, 0.25f);
  kiln::io::write_exr(dir / "h.exr", h, {});
  auto job = job_in(dir,
                    "[bake.n]\nkind = \"noise\"\nsize = 16\noctaves = 3\n"
                    "[bake.from_noise]\nkind = \"bump\"\ninput = \"n\"\noutput = \"a.exr\"\n"
                    "[bake.from_file]\nkind = \"bump\"\ninput = \"h.exr\"\noutput = \"b.exr\"\n");
  auto attrs = [&](const char* file) {
    auto a = kiln::io::read_exr_string_attributes(dir / file);
    return std::map<std::string, std::string>(a.begin(), a.end());
  };
  test_session().bake(job, {});
  auto a = attrs("a.exr"), b = attrs("b.exr");
  EXPECT_NE(a["kiln:recipe"].find("[bake.n]\nkind = \"noise\""), std::string::npos) << a["kiln:recipe"];
  EXPECT_NE(a["kiln:recipe"].find("octaves = 3\n"), std::string::npos);
  EXPECT_NE(b["kiln:recipe"].find("xxh3-128"), std::string::npos) << b["kiln:recipe"];
  const std::string before = b["kiln:recipeHash"];
  test_session().bake(job, {"from_file"});
  EXPECT_EQ(attrs("b.exr")["kiln:recipeHash"], before);
  h.pixels[17] = 0.5f;
  kiln::io::write_exr(dir / "h.exr", h, {});
  test_session().bake(job, {"from_file"});
  EXPECT_NE(attrs("b.exr")["kiln:recipeHash"], before);
}
