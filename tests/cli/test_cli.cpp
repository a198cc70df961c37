// The kiln binary as scripts use it: arguments, exit codes, messages on stderr, JSON on stdout,
// and nothing written when a run fails.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>

#include "kiln/io/exr_writer.h"

namespace fs = std::filesystem;

namespace {

struct Outcome {
  int code;
  std::string out, err;
};

std::string read_file(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

fs::path scratch(const std::string& name) {
  fs::path d = fs::temp_directory_path() / ("kiln_cli_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Runs kiln with `args` in folder `cwd`, with extra environment assignments `env`.
Outcome run_kiln(const std::vector<std::string>& args, const fs::path& cwd, const std::string& env = "") {
  fs::path out = cwd / ".stdout", err = cwd / ".stderr";
  std::string cmd = "cd " + quote(cwd.string()) + " && " + env + " " + quote(KILN_BINARY);
  for (const auto& a : args) cmd += " " + quote(a);
  cmd += " >" + quote(out.string()) + " 2>" + quote(err.string()) + " </dev/null";
  int status = std::system(cmd.c_str());
  Outcome r{WIFEXITED(status) ? WEXITSTATUS(status) : -1, read_file(out), read_file(err)};
  fs::remove(out);
  fs::remove(err);
  return r;
}

// Everything in a folder, for "nothing was written" checks.
std::vector<std::string> listing(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::recursive_directory_iterator(dir)) names.push_back(fs::relative(e.path(), dir).string());
  std::sort(names.begin(), names.end());
  return names;
}

void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

#define EXPECT_CONTAINS(haystack, needle) EXPECT_NE((haystack).find(needle), std::string::npos) << (haystack)

}  // namespace

TEST(Cli, NoiseOneShotWritesAnExrAndSaysWhere) {
  fs::path d = scratch("oneshot");
  Outcome r = run_kiln({"noise", "--size", "64", "--frequency", "4", "--octaves", "3", "-o", "n.exr"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(d / "n.exr"));
  EXPECT_CONTAINS(r.err, "wrote");
  EXPECT_EQ(listing(d), (std::vector<std::string>{"n.exr"}));  // no temporary left behind
}

TEST(Cli, HelpExplainsEveryNoiseKeyWithItsDefault) {
  Outcome r = run_kiln({"noise", "--help"}, fs::temp_directory_path());
  EXPECT_EQ(r.code, 0);
  for (const char* key : {"--size", "--frequency", "--origin", "--octaves", "--lacunarity", "--gain", "--fractal",
                          "--tileable", "--permutation", "--derivatives", "--normalize", "--format", "--compression",
                          "--device", "--validation", "--memory-budget", "--json", "-o,--output"})
    EXPECT_CONTAINS(r.out, key);
  EXPECT_CONTAINS(r.out, "default 512");
  EXPECT_CONTAINS(r.out, "Exit codes");
}

TEST(Cli, BadFlagValueNamesTheOptionAndValueAndExits1) {
  fs::path d = scratch("badflag");
  Outcome r = run_kiln({"noise", "--octaves", "0", "-o", "n.exr"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "kiln: error: --octaves 0: must be an integer 1..32 (got 0)");
  r = run_kiln({"noise", "--size", "12x", "-o", "n.exr"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "--size 12x");
  EXPECT_TRUE(listing(d).empty());
}

TEST(Cli, UnknownOptionSuggestsTheNearestAndExits1) {
  fs::path d = scratch("unknown");
  Outcome r = run_kiln({"noise", "--octavs", "3", "-o", "n.exr"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "unknown option --octavs");
  EXPECT_CONTAINS(r.err, "did you mean --octaves?");
  EXPECT_EQ(run_kiln({"frobnicate"}, d).code, 1);
  EXPECT_EQ(run_kiln({"noise", "--size", "8"}, d).code, 1);  // -o is required
  EXPECT_TRUE(listing(d).empty());
}

TEST(Cli, JobFileErrorsHaveFileLineColumnAndWriteNothing) {
  fs::path d = scratch("joberr");
  write(d / "job.toml", "[bake.ok]\nkind = \"noise\"\nsize = 16\noutput = \"ok.exr\"\n"
                        "[bake.bad]\nkind = \"noise\"\nlacunarity = 99\noutput = \"bad.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "kiln: error: job.toml:7:14: error: bake.bad.lacunarity must be a number 1..16 (got 99)");
  EXPECT_EQ(listing(d), (std::vector<std::string>{"job.toml"}));
  r = run_kiln({"check", "job.toml"}, d);
  EXPECT_EQ(r.code, 1);
  write(d / "job.toml", "[bake.x]\nkind = \"noise\"\nsize = [16, 16\n");
  r = run_kiln({"check", "job.toml"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "job.toml:3:");
}

TEST(Cli, CheckValidatesWithoutBaking) {
  fs::path d = scratch("check");
  write(d / "job.toml", "[bake.a]\nkind = \"noise\"\noutput = \"a.exr\"\n[bake.b]\nkind = \"noise\"\noutput = \"b.exr\"\n");
  Outcome r = run_kiln({"check", "job.toml", "b"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, "would bake: b\n");
  EXPECT_EQ(listing(d), (std::vector<std::string>{"job.toml"}));
}

TEST(Cli, CheckReportsAMissingInputFileAtItsKey) {
  fs::path d = scratch("checkinput");
  write(d / "job.toml", "[bake.b]\nkind = \"bump\"\ninput = \"nowhere.png\"\noutput = \"b.exr\"\n");
  Outcome r = run_kiln({"check", "job.toml"}, d);
  EXPECT_EQ(r.code, 2);
  EXPECT_CONTAINS(r.err, "job.toml:3:9: error: bake.b.input: no such file");
  r = run_kiln({"bake", "job.toml"}, d);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(listing(d), (std::vector<std::string>{"job.toml"}));
}

TEST(Cli, MissingJobFileIsAnIoErrorExit2) {
  fs::path d = scratch("missing");
  Outcome r = run_kiln({"bake", "nope.toml"}, d);
  EXPECT_EQ(r.code, 2);
  EXPECT_CONTAINS(r.err, "kiln: error: cannot read job file nope.toml");
}

TEST(Cli, UnwritableOutputFolderIsExit2AndLosesNothing) {
  fs::path d = scratch("unwritable");
  write(d / "blocker", "a file where a folder should be");
  write(d / "job.toml", "[job]\noutput_dir = \"blocker/out\"\n[bake.a]\nkind = \"noise\"\nsize = 8\noutput = \"a.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml"}, d);
  EXPECT_EQ(r.code, 2);
  EXPECT_CONTAINS(r.err, "blocker");
  EXPECT_EQ(read_file(d / "blocker"), "a file where a folder should be");
}

TEST(Cli, NoVulkanDeviceIsExit4WithInstallAdvice) {
  fs::path d = scratch("nodevice");
  Outcome r = run_kiln({"noise", "--size", "8", "-o", "n.exr"}, d,
               "VK_ICD_FILENAMES=/nonexistent/icd.json VK_DRIVER_FILES=/nonexistent/icd.json KILN_VALIDATION=0");
  EXPECT_EQ(r.code, 4) << r.err;
  EXPECT_CONTAINS(r.err, "mesa-vulkan-drivers");
  EXPECT_TRUE(listing(d).empty());
}

TEST(Cli, OverBudgetIsExit5AndWritesNothing) {
  fs::path d = scratch("budget");
  Outcome r = run_kiln({"noise", "--size", "2048", "--memory-budget", "8MiB", "-o", "n.exr"}, d);
  EXPECT_EQ(r.code, 5);
  EXPECT_CONTAINS(r.err, "over the memory budget of 8.0 MiB");
  EXPECT_TRUE(listing(d).empty());
  r = run_kiln({"noise", "--memory-budget", "lots", "-o", "n.exr"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "--memory-budget lots");
}

TEST(Cli, AJobWhoseLaterEntryIsOverBudgetWritesNothingAtAll) {
  fs::path d = scratch("budgetjob");
  write(d / "job.toml", "[bake.small]\nkind = \"noise\"\nsize = 16\noutput = \"small.exr\"\n"
                        "[bake.big]\nkind = \"noise\"\nsize = 4096\noutput = \"big.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml", "--memory-budget", "16MiB"}, d);
  EXPECT_EQ(r.code, 5);
  EXPECT_CONTAINS(r.err, "bake.big needs 64.3 MiB of device memory");
  EXPECT_EQ(listing(d), (std::vector<std::string>{"job.toml"}));
}

TEST(Cli, TooManyLatticeCellsForFloatIsExit5) {
  fs::path d = scratch("cells");
  Outcome r = run_kiln({"noise", "--frequency", "1000000", "--octaves", "5", "-o", "n.exr"}, d);
  EXPECT_EQ(r.code, 5);
  EXPECT_CONTAINS(r.err, "2^23");
  EXPECT_TRUE(listing(d).empty());
}

TEST(Cli, TargetsAndJsonReportShowWhatWasBakedAndSkipped) {
  fs::path d = scratch("targets");
  write(d / "job.toml", "[job]\noutput_dir = \"out\"\n"
                        "[bake.a]\nkind = \"noise\"\nsize = 16\noutput = \"a.exr\"\n"
                        "[bake.b]\nkind = \"noise\"\nsize = 16\noutput = \"b.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml", "b", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, "\"name\": \"a\", \"kind\": \"noise\", \"status\": \"skipped\", \"reason\": \"not needed by the targets\"");
  EXPECT_CONTAINS(r.out, "\"name\": \"b\", \"kind\": \"noise\", \"status\": \"baked\"");
  EXPECT_CONTAINS(r.out, "\"gpu_ms\": ");
  EXPECT_CONTAINS(r.out, "\"bytes\": ");
  EXPECT_FALSE(fs::exists(d / "out" / "a.exr"));
  EXPECT_TRUE(fs::exists(d / "out" / "b.exr"));
}

TEST(Cli, SetAndOutputDirOverrideTheJob) {
  fs::path d = scratch("overrides");
  write(d / "job.toml", "[bake.a]\nkind = \"noise\"\nsize = 16\noutput = \"a.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml", "--set", "a.size=24,8", "-o", "elsewhere", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(d / "elsewhere" / "a.exr"));
  EXPECT_FALSE(fs::exists(d / "a.exr"));
  r = run_kiln({"bake", "job.toml", "--set", "a.size=0"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "--set a.size=0: must be");
}

TEST(Cli, DevicesListsLavapipeAndItsLimits) {
  Outcome r = run_kiln({"devices"}, fs::temp_directory_path());
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, "storage buffer binding");
  EXPECT_CONTAINS(r.out, "usable");
  EXPECT_EQ(run_kiln({"noise", "--device", "no-such-gpu", "-o", "x.exr"}, scratch("dev")).code, 4);
}

TEST(Cli, BumpOfANaNHeightIsInvalidInputExit3AndWritesNothing) {
  fs::path d = scratch("nanheight");
  kiln::io::Image img;
  img.width = img.height = 8;
  img.channels = {"Y"};
  img.pixels.assign(64, 0.5f);
  img.at(6, 2, 0) = std::numeric_limits<float>::infinity();
  kiln::io::write_exr(d / "h.exr", img, {});
  Outcome r = run_kiln({"bump", "h.exr", "-o", "out/d.exr"}, d);
  EXPECT_EQ(r.code, 3);
  EXPECT_CONTAINS(r.err, "texel (6, 2) of channel Y is infinite");
  EXPECT_FALSE(fs::exists(d / "out"));
  r = run_kiln({"bump", "-o", "d.exr"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "kiln bump needs an INPUT");
  r = run_kiln({"bump", "missing.exr", "-o", "d.exr"}, d);
  EXPECT_EQ(r.code, 2);
  EXPECT_CONTAINS(r.err, "missing.exr: no such file");
}

TEST(Cli, HalfPrecisionHeightsGetAWarning) {
  fs::path d = scratch("halfheight");
  kiln::io::Image img;
  img.width = img.height = 16;
  img.channels = {"Y"};
  img.pixels.resize(256);
  for (int k = 0; k < 256; ++k) img.pixels[k] = float(k % 16) / 16;
  kiln::io::ExrOptions half;
  half.pixel_type = kiln::io::PixelType::Half;
  kiln::io::write_exr(d / "h.exr", img, half);
  Outcome r = run_kiln({"bump", "h.exr", "-o", "d.exr"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.err, "kiln: warning: ");
  EXPECT_CONTAINS(r.err, "stores heights as half");
  kiln::io::write_exr(d / "f.exr", img, {});
  r = run_kiln({"bump", "f.exr", "-o", "d.exr"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
}

TEST(Cli, ShowcaseSampleBakes) {
  fs::path d = scratch("showcase");
  Outcome r = run_kiln({"bake", fs::path(KILN_SOURCE_DIR) / "samples" / "showcase.toml", "-o", d.string(), "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, "\"status\": \"baked\"");
  for (const char* out : {"perlin.exr", "fbm_height.exr", "ridges.exr", "far_away.exr", "height_derivatives.exr",
                          "height_normals.exr", "height_normals.png", "torus_normals.exr", "sphere_positions.exr"})
    EXPECT_TRUE(fs::exists(d / out)) << out;
}
