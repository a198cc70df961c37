// The kiln binary as scripts use it: arguments, exit codes, messages on stderr, JSON on stdout,
// and nothing written when a run fails.
#include <ImfChannelList.h>
#include <ImfDeepFrameBuffer.h>
#include <ImfDeepScanLineOutputFile.h>
#include <ImfHeader.h>
#include <ImfPartType.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>

#include "cli_support.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "kiln/io/images.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using namespace kiln::clitest;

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
  write(d / "job.toml",
        "[bake.ok]\nkind = \"noise\"\nsize = 16\noutput = \"ok.exr\"\n"
        "[bake.bad]\nkind = \"noise\"\nlacunarity = 99\noutput = \"bad.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml"}, d);
  EXPECT_EQ(r.code, 1);
  // As a compiler's: the position first, no "kiln: error:" before it (editors and CI problem matchers).
  EXPECT_EQ(r.err.rfind("job.toml:7:14: error: bake.bad.lacunarity must be a number 1..16 (got 99)\n", 0), 0u) << r.err;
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
  write(d / "job.toml",
        "[bake.a]\nkind = \"noise\"\noutput = \"a.exr\"\n[bake.b]\nkind = \"noise\"\noutput = \"b.exr\"\n");
  Outcome r = run_kiln({"check", "job.toml", "b"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, "ok, 2 entries; would bake: b (missing ");
  EXPECT_CONTAINS(r.out, "; not needed: 1\n");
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
  write(d / "job.toml",
        "[job]\noutput_dir = \"blocker/out\"\n[bake.a]\nkind = \"noise\"\nsize = 8\noutput = \"a.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml"}, d);
  EXPECT_EQ(r.code, 2);
  EXPECT_CONTAINS(r.err, "blocker");
  EXPECT_EQ(read_file(d / "blocker"), "a file where a folder should be");
}

TEST(Cli, NoVulkanDeviceIsExit4WithInstallAdvice) {
  fs::path d = scratch("nodevice");
  Outcome r =
      run_kiln({"noise", "--size", "8", "-o", "n.exr"}, d,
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

// An input image is held to the budget from its header, before it is read: as float it would
// take 512 x 512 x 3 x 4 bytes = 3 MiB, over 2 MiB (the bump's own buffers are not reached). Of one
// channel (1 MiB) it passes, and the bump's own 3 MiB are what is refused.
TEST(Cli, AnInputOverTheMemoryBudgetIsRefusedFromItsHeader) {
  fs::path d = scratch("budget_input");
  kiln::io::write_exr(d / "big.exr", filled(512, 512, 3, 0.5f), {.pixel_type = kiln::PixelType::Half});
  Outcome r = run_kiln({"bump", "big.exr", "--memory-budget", "2MiB", "-o", "n.exr"}, d);
  EXPECT_EQ(r.code, 5);
  EXPECT_CONTAINS(r.err, (d / "big.exr").string() +
                             " is 512x512 with 3 channels, which takes 3.0 MiB as float, over "
                             "the memory budget of 2.0 MiB");
  EXPECT_EQ(listing(d), (std::vector<std::string>{"big.exr"}));
  r = run_kiln({"bump", "big.exr", "--memory-budget", "2MiB", "--input_channels", "G", "-o", "n.exr"}, d);
  EXPECT_EQ(r.code, 5);
  EXPECT_CONTAINS(r.err, "kiln bump needs 3.0 MiB of device memory, over the memory budget of 2.0 MiB");
}

TEST(Cli, AJobWhoseLaterEntryIsOverBudgetWritesNothingAtAll) {
  fs::path d = scratch("budgetjob");
  write(d / "job.toml",
        "[bake.small]\nkind = \"noise\"\nsize = 16\noutput = \"small.exr\"\n"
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
  write(d / "job.toml",
        "[job]\noutput_dir = \"out\"\n"
        "[bake.a]\nkind = \"noise\"\nsize = 16\noutput = \"a.exr\"\n"
        "[bake.b]\nkind = \"noise\"\nsize = 16\noutput = \"b.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml", "b", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out,
                  "\"name\": \"a\", \"kind\": \"noise\", \"status\": \"skipped\", \"action\": \"not needed\", "
                  "\"reason\": \"not needed by "
                  "the targets\"");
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
  EXPECT_CONTAINS(r.err, "--input: no such file");
  EXPECT_CONTAINS(r.err, "missing.exr");
}

TEST(Cli, HalfPrecisionHeightsGetAWarning) {
  fs::path d = scratch("halfheight");
  kiln::io::Image img;
  img.width = img.height = 16;
  img.channels = {"Y"};
  img.pixels.resize(256);
  for (int k = 0; k < 256; ++k) img.pixels[k] = float(k % 16) / 16;
  kiln::io::ExrOptions as_half;
  as_half.pixel_type = kiln::io::PixelType::Half;
  kiln::io::write_exr(d / "h.exr", img, as_half);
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
  Outcome r =
      run_kiln({"bake", fs::path(KILN_SOURCE_DIR) / "samples" / "showcase.toml", "-o", d.string(), "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, "\"status\": \"baked\"");
  for (const char* out : {"perlin.exr",
                          "fbm_height.exr",
                          "ridges.exr",
                          "far_away.exr",
                          "height_derivatives.exr",
                          "height_normals.exr",
                          "height_normals.png",
                          "torus_normals.exr",
                          "sphere_positions.exr",
                          "env/courtyard_openexr.exr",
                          "env/courtyard_sphere.exr",
                          "env/courtyard_sphere.png",
                          "env/courtyard_turned.exr",
                          "env/courtyard_hcross.png",
                          "rd/spots_0000.exr",
                          "rd/spots_4000.exr",
                          "rd/stripes_2000.exr",
                          "rd/labyrinth_4000.exr",
                          "rd/labyrinth_4000.png",
                          "rd/turing_12000.exr",
                          "rd/turing_8000.png",
                          "preview/glass_teapot.exr",
                          "preview/glass_teapot.png",
                          "preview/bumped_mirror_sphere.exr"})
    EXPECT_TRUE(fs::exists(d / out)) << out;
  const auto sphere = kiln::io::image_info(d / "preview/bumped_mirror_sphere.exr");
  EXPECT_EQ(std::make_pair(sphere.width, sphere.height), std::make_pair(768, 384));  // Blinn | exact
  // The panorama in every GL layout: each face's texels are the same values wherever it lies (each
  // texel's direction is computed from its position in its face alone), -Z of the vertical cross
  // turned half a turn.
  const auto hcross = kiln::io::read_image(d / "env/courtyard_hcross.exr");
  const auto vcross = kiln::io::read_image(d / "env/courtyard_vcross.exr");
  const auto strip = kiln::io::read_image(d / "env/courtyard_strip.exr");
  const int n = 256;  // courtyard.exr is 1024 wide: faces of 1024 / 4
  ASSERT_EQ(hcross.width, 4 * n);
  ASSERT_EQ(vcross.height, 4 * n);
  ASSERT_EQ(strip.width, 6 * n);
  const int h_at[6][2] = {{2, 1}, {0, 1}, {1, 0}, {1, 2}, {1, 1}, {3, 1}};
  const int v_at[6][2] = {{2, 1}, {0, 1}, {1, 0}, {1, 2}, {1, 1}, {1, 3}};
  const char* names[6] = {"px", "nx", "py", "ny", "pz", "nz"};
  for (int f = 0; f < 6; ++f) {
    const auto file = kiln::io::read_image(d / (std::string("env/courtyard_") + names[f] + ".exr"));
    ASSERT_EQ(file.width, n);
    int mismatches = 0;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) {
          const float h = hcross.at(h_at[f][0] * n + i, h_at[f][1] * n + j, c);
          const int vi = f == 5 ? n - 1 - i : i, vj = f == 5 ? n - 1 - j : j;
          mismatches += h != vcross.at(v_at[f][0] * n + vi, v_at[f][1] * n + vj, c);
          mismatches += h != strip.at(f * n + i, j, c);
          mismatches += h != file.at(i, j, c);
        }
    EXPECT_EQ(mismatches, 0) << "face " << names[f];
  }
}

TEST(Cli, EnvmapRefusesALatLongThatIsNot2To1UnlessAllowed) {
  fs::path d = scratch("env_aspect");
  env_image(d, "wide.exr", 300, 200);
  const auto before = listing(d);
  Outcome r = run_kiln({"envmap", "wide.exr", "--from", "latlong", "-o", "cube.exr"}, d);
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_CONTAINS(r.err, "is 300x200, not 2:1");
  EXPECT_CONTAINS(r.err, "allow_aspect");
  r = run_kiln({"envmap", "wide.exr", "-o", "cube.exr"}, d);  // by its shape: no map kiln knows
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_CONTAINS(r.err, "no environment map shape");
  EXPECT_EQ(listing(d), before);
  r = run_kiln({"envmap", "wide.exr", "--from", "latlong", "--allow_aspect", "-o", "cube.exr"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(d / "cube.exr"));
}

TEST(Cli, EnvmapRejectsNonSquareFacesAndUnknownLayoutsAndWritesNothing) {
  fs::path d = scratch("env_layouts");
  env_image(d, "pano.exr", 256, 128);
  env_image(d, "cross.exr", 1000, 700);
  write(d / "cube.exr", "an earlier output that must survive");
  const auto before = listing(d);
  struct Case {
    std::vector<std::string> args;
    int code;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"cross.exr", "--from", "cube", "--input_layout", "hcross"}, 3, "no hcross cube of square faces"},
      {{"cross.exr", "--from", "cube"}, 3, "is 1000x700, which is no cube layout"},
      {{"pano.exr", "--layout", "hcros"}, 1, "did you mean 'hcross'"},
      {{"pano.exr", "--size", "100,50"}, 1, "cube faces are square"},
      {{"pano.exr", "--to", "sphere", "--size", "100,50"}, 1, "a sphere map is square"},
      {{"pano.exr", "--samples", "5"}, 1, "must be a square"},
      {{"pano.exr", "--layout", "faces"}, 1, "needs {face} in its path"},
      {{"pano.exr", "--to", "latlong", "--layout", "strip"}, 1, "lays out cube faces"},
  };
  for (const auto& c : cases) {
    std::vector<std::string> args = {"envmap"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    args.insert(args.end(), {"-o", "cube.exr"});
    Outcome r = run_kiln(args, d);
    EXPECT_EQ(r.code, c.code) << c.args[1] << ": " << r.err;
    EXPECT_CONTAINS(r.err, c.message);
  }
  Outcome r = run_kiln({"envmap", "pano.exr", "--layout", "hcross", "-o", "cube_{face}.exr"}, d);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_CONTAINS(r.err, "holds {face}, which only layout = \"faces\" fills");
  EXPECT_EQ(listing(d), before);
  EXPECT_EQ(read_file(d / "cube.exr"), "an earlier output that must survive");
}

TEST(Cli, EnvmapReadsSixFaceFilesAndNamesAMissingOne) {
  fs::path d = scratch("env_faces");
  env_image(d, "pano.exr", 256, 128);
  Outcome r = run_kiln({"envmap", "pano.exr", "-o", "face_{face}.exr"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"px", "nx", "py", "ny", "pz", "nz"})
    EXPECT_TRUE(fs::exists(d / (std::string("face_") + f + ".exr")));
  r = run_kiln({"envmap", "face_{face}.exr", "--to", "latlong", "-o", "back.exr"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto back = kiln::io::read_image(d / "back.exr");
  EXPECT_EQ(back.width, 256);  // four faces of 64 around
  EXPECT_EQ(back.height, 128);
  EXPECT_NEAR(back.at(128, 64, 1), 0.5f, 1e-6);  // G is 0.5 everywhere: any tap mix keeps it
  fs::remove(d / "face_ny.exr");
  write(d / "job.toml",
        "[bake.back]\nkind = \"envmap\"\ninput = \"face_{face}.exr\"\nto = \"latlong\"\noutput = \"b.exr\"\n");
  r = run_kiln({"check", "job.toml"}, d);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_CONTAINS(r.err, "job.toml:3:9: error: bake.back.input: no such file");
  EXPECT_CONTAINS(r.err, "face_ny.exr");
}

// input_layout = "faces": one N x 6N image of six faces stacked +X..-Z in kiln's GL orientation
// (what layout = "faces" holds in memory, and the Python module returns). Read back to a lat-long
// it must equal the cross's round trip bit for bit: every layout places the same face texels (the
// kernel takes a texel's direction from its place within its face), and a cube is sampled face by
// face whatever its layout. Without the key the same file is OpenEXR's cube (another orientation),
// as kiln always read an N x 6N file, with a warning that says how to read it otherwise.
TEST(Cli, EnvmapReadsSixFacesStackedInOneFileAsInputLayoutFaces) {
  fs::path d = scratch("env_stack");
  const fs::path pano = fs::path(KILN_SOURCE_DIR) / "samples" / "courtyard.exr";
  ASSERT_EQ(run_kiln({"envmap", pano.string(), "--size", "32", "-o", "f_{face}.exr"}, d).code, 0);
  ASSERT_EQ(run_kiln({"envmap", pano.string(), "--size", "32", "--layout", "hcross", "-o", "cross.exr"}, d).code, 0);
  kiln::io::Image stack;
  for (const char* f : {"px", "nx", "py", "ny", "pz", "nz"}) {
    const kiln::io::Image face = kiln::io::read_image(d / (std::string("f_") + f + ".exr"));
    stack.width = face.width;
    stack.height += face.height;
    stack.channels = face.channels;
    stack.pixels.insert(stack.pixels.end(), face.pixels.begin(), face.pixels.end());
  }
  kiln::io::write_exr(d / "stack.exr", stack, {});  // no envmap attribute
  Outcome r = run_kiln({"envmap", "cross.exr", "--to", "latlong", "--size", "128", "-o", "via_cross.exr"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  r = run_kiln(
      {"envmap", "stack.exr", "--input_layout", "faces", "--to", "latlong", "--size", "128", "-o", "via_stack.exr"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("warning"), std::string::npos) << r.err;
  const kiln::io::Image want = kiln::io::read_image(d / "via_cross.exr");
  EXPECT_EQ(kiln::io::read_image(d / "via_stack.exr").pixels, want.pixels);

  // Undeclared, the file is read as OpenEXR's cube, and the warning says so and names the key.
  r = run_kiln({"envmap", "stack.exr", "--to", "latlong", "--size", "128", "-o", "as_openexr.exr"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.err, "stack.exr is 32x192 without OpenEXR's envmap attribute: read as OpenEXR's cube");
  EXPECT_CONTAINS(r.err, "set input_layout = \"openexr\" to say so, or \"faces\" for six faces stacked");
  EXPECT_NE(kiln::io::read_image(d / "as_openexr.exr").pixels, want.pixels);

  // The key in a job file, for every kind that reads an environment: ibl's SH of the stack are
  // those of the six face files.
  write(d / "job.toml",
        "[bake.files]\nkind = \"ibl\"\nmap = \"sh\"\ninput = \"f_{face}.exr\"\noutput = \"files.json\"\n"
        "[bake.stack]\nkind = \"ibl\"\nmap = \"sh\"\ninput = \"stack.exr\"\ninput_layout = \"faces\"\n"
        "output = \"stack.json\"\n");
  r = run_kiln({"bake", "job.toml"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string files = read_file(d / "files.json"), stacked = read_file(d / "stack.json");
  EXPECT_EQ(files.substr(0, files.find("\"kiln:")), stacked.substr(0, stacked.find("\"kiln:")));

  // A layout the input cannot be is refused at the key, writing nothing.
  r = run_kiln({"envmap", "cross.exr", "--input_layout", "faces", "--to", "latlong", "-o", "bad.exr"}, d);
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_CONTAINS(r.err, "is 128x96, which is no faces cube of square faces (a faces cube is N x 6N");
  r = run_kiln({"envmap", "f_{face}.exr", "--input_layout", "hcross", "--to", "latlong", "-o", "bad.exr"}, d);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_CONTAINS(r.err, "--input_layout hcross: is \"hcross\", but ");
  EXPECT_CONTAINS(r.err, "f_{face}.exr is six face files ({face} in its path), which are faces");
  EXPECT_FALSE(fs::exists(d / "bad.exr"));
}

TEST(Cli, EnvmapHalfOutputReportsValuesAboveHalfsRange) {
  fs::path d = scratch("env_half");
  env_image(d, "sun.exr", 64, 32, 1e5f);
  Outcome r = run_kiln({"envmap", "sun.exr", "--format", "half", "-o", "cube.exr"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.err, "exceed half's largest finite value 65504");
  r = run_kiln({"envmap", "sun.exr", "-o", "cube_float.exr"}, d);  // float keeps them: never clamped
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(kiln::io::read_image(d / "cube_float.exr").at(24, 24, 0), 1e5f);  // inside +Z of the cross
}

TEST(Cli, RdRefusesAStepPastTheStabilityLimitAndStatesIt) {
  fs::path d = scratch("rd_limit");
  Outcome r = run_kiln({"rd", "--model", "linear", "--dt", "0.3", "--steps", "10", "-o", "c.exr"}, d);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_CONTAINS(r.err, "--dt 0.3: exceeds the explicit Euler stability limit 0.25 = 2 h^2 / (8 a^2 + b h^2)");
  EXPECT_CONTAINS(r.err, "substeps = \"auto\"");
  // The default dt, past the linear model's limit: the message says the value was the default.
  r = run_kiln({"rd", "--model", "linear", "--steps", "10", "-o", "c.exr"}, d);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_CONTAINS(r.err, "--dt 1 (the default): exceeds the explicit Euler stability limit 0.25");
  // A model's own keys given to another model are refused, not ignored.
  r = run_kiln({"rd", "--model", "linear", "--dt", "0.2", "--feed", "0.03", "--steps", "10", "-o", "c.exr"}, d);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_CONTAINS(r.err, "--feed 0.03: applies to model = \"gray-scott\" only (model is \"linear\")");
  r = run_kiln({"rd", "--model", "linear", "--dt", "0.3", "--stencil", "9-point", "--steps", "10", "-o", "c.exr"}, d);
  EXPECT_EQ(r.code, 0) << r.err;  // the 9-point stencil allows 1.5x: 0.375
  r = run_kiln({"rd", "--model", "linear", "--dt", "0.3", "--substeps", "auto", "--steps", "10", "-o", "c2.exr"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  r = run_kiln({"rd", "--every", "5", "--steps", "10", "-o", "c3.exr"}, d);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_CONTAINS(r.err, "no {frame}");
}

TEST(Cli, RdBlowUpStopsAtItsStepAndKeepsTheFramesBeforeIt) {
  fs::path d = scratch("rd_blowup");
  kiln::io::Image init;
  init.width = init.height = 16;
  init.channels = {"U", "V"};
  init.pixels.assign(16 * 16 * 2, 0.0f);
  for (int k = 0; k < 256; ++k)
    init.pixels[2 * k] = 1.45f, init.pixels[2 * k + 1] = 0.5f;  // V grows past 1.5 at step 3
  kiln::io::write_exr(d / "hot.exr", init, {});
  Outcome r = run_kiln({"rd", "--init", "hot.exr", "--every", "1", "--steps", "10", "-o", "f_{frame}.exr"}, d);
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_CONTAINS(r.err, "blew up at step 3");
  EXPECT_CONTAINS(r.err, "frames up to step 2 were written");
  EXPECT_EQ(listing(d), (std::vector<std::string>{"f_0000.exr", "f_0001.exr", "f_0002.exr", "hot.exr"}));
  for (int step = 0; step < 3; ++step) {
    const auto attrs = kiln::io::read_exr_string_attributes(d / ("f_000" + std::to_string(step) + ".exr"));
    bool found = false;
    for (const auto& [k, v] : attrs) found |= k == "kiln:step" && v == std::to_string(step);
    EXPECT_TRUE(found) << step;
  }
}

TEST(Cli, RdSequencesAreDeterministicAndNumberTheirFrames) {
  fs::path a = scratch("rd_frames_a"), b = scratch("rd_frames_b");
  for (const fs::path& d : {a, b}) {
    Outcome r = run_kiln(
        {"rd", "--size", "64", "--init", "spots", "--steps", "300", "--every", "100", "-o", "f_{frame}.exr"}, d);
    ASSERT_EQ(r.code, 0) << r.err;
  }
  EXPECT_EQ(listing(a), (std::vector<std::string>{"f_0000.exr", "f_0100.exr", "f_0200.exr", "f_0300.exr"}));
  for (const char* f : {"f_0000.exr", "f_0100.exr", "f_0200.exr", "f_0300.exr"})
    EXPECT_TRUE(read_file(a / f) == read_file(b / f)) << f << " differs between two identical runs";
}

TEST(Cli, RdFramesAtListedStepsAndFeedingABumpMap) {
  fs::path d = scratch("rd_feeds");
  write(
      d / "job.toml",
      "[bake.pattern]\nkind = \"rd\"\nsize = 64\nsteps = 400\ninit = \"spots\"\nframes = [0, 7, 150]\n"
      "output = \"p_{frame}.exr\"\n\n"
      "[bake.relief]\nkind = \"bump\"\ninput = \"pattern\"\nchannel = 1\nheight_scale = 2\noutput = \"relief.exr\"\n");
  // (Another job reads the frame as a file: within one job, a file an entry writes is read through the entry.)
  write(d / "file.toml",
        "[bake.relief_from_file]\nkind = \"bump\"\ninput = \"p_0400.exr\"\nchannel = 1\nheight_scale = 2\n"
        "output = \"relief_file.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml", "pattern", "relief"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"p_0000.exr", "p_0007.exr", "p_0150.exr", "p_0400.exr", "relief.exr"})
    EXPECT_TRUE(fs::exists(d / f)) << f;
  EXPECT_FALSE(fs::exists(d / "p_0001.exr"));
  // The bump map of the entry in memory is the bump map of its last frame on disk: V, untouched.
  r = run_kiln({"bake", "file.toml"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto a = kiln::io::read_image(d / "relief.exr"), b = kiln::io::read_image(d / "relief_file.exr");
  EXPECT_TRUE(a.pixels == b.pixels);
  write(d / "bad.toml", "[bake.p]\nkind = \"rd\"\nframes = [0, 2.5]\noutput = \"p_{frame}.exr\"\n");
  r = run_kiln({"check", "bad.toml"}, d);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_CONTAINS(r.err, "bad.toml:3:10: error: bake.p.frames lists step 2.5, which is no whole step");
}

namespace {

std::string bake_json(const fs::path& dir, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args = {"bake", "job.toml", "--json"};
  args.insert(args.end(), extra.begin(), extra.end());
  Outcome r = run_kiln(args, dir);
  EXPECT_EQ(r.code, 0) << r.err;
  return r.out;
}

const char* kSceneJob =
    "[bake.height]\nkind = \"noise\"\nsize = 64\nfrequency = 4\ntileable = true\noutput = \"height.exr\"\n\n"
    "[bake.normals]\nkind = \"bump\"\ninput = \"height\"\nmap = \"normal\"\noutput = \"normals.exr\"\n\n"
    "[bake.from_file]\nkind = \"bump\"\ninput = \"in.exr\"\noutput = \"from_file.exr\"\n\n"
    "[bake.other]\nkind = \"noise\"\nsize = 32\noutput = \"other.exr\"\n";

}  // namespace

TEST(Cli, ASecondBakeRewritesNothingAndOneChangedKeyRebakesItsEntryAndDependents) {
  fs::path d = scratch("incremental");
  env_image(d, "in.exr", 32, 32);
  write(d / "job.toml", kSceneJob);
  std::string first = bake_json(d);
  EXPECT_EQ(count_of(first, "\"status\": \"baked\""), 4u);
  std::map<std::string, fs::file_time_type> mtimes;
  for (const char* f : {"height.exr", "normals.exr", "from_file.exr", "other.exr"})
    mtimes[f] = fs::last_write_time(d / f);
  std::string second = bake_json(d);
  EXPECT_EQ(count_of(second, "\"action\": \"up to date\""), 4u) << second;
  EXPECT_EQ(count_of(second, "\"status\": \"baked\""), 0u);
  EXPECT_CONTAINS(second, "\"gpu_ms\": 0.0,");
  for (const auto& [f, t] : mtimes) EXPECT_EQ(fs::last_write_time(d / f), t) << f;
  // height changes: it and normals (which uses it) are rebaked, the others are not
  Outcome dry = run_kiln({"bake", "job.toml", "-n", "--set", "height.frequency=5"}, d);
  EXPECT_EQ(dry.code, 0) << dry.err;
  EXPECT_CONTAINS(dry.out, "height: bake (key frequency changed)");
  EXPECT_CONTAINS(dry.out, "normals: bake (entry height changed)");
  EXPECT_CONTAINS(dry.out, "other: up to date");
  for (const auto& [f, t] : mtimes) EXPECT_EQ(fs::last_write_time(d / f), t) << f;  // -n wrote nothing
  std::string third = bake_json(d, {"--set", "height.frequency=5"});
  EXPECT_EQ(count_of(third, "\"status\": \"baked\""), 2u) << third;
  EXPECT_NE(fs::last_write_time(d / "height.exr"), mtimes["height.exr"]);
  EXPECT_NE(fs::last_write_time(d / "normals.exr"), mtimes["normals.exr"]);
  EXPECT_EQ(fs::last_write_time(d / "other.exr"), mtimes["other.exr"]);
  EXPECT_EQ(fs::last_write_time(d / "from_file.exr"), mtimes["from_file.exr"]);
  // -f rebakes regardless
  EXPECT_EQ(count_of(bake_json(d, {"--set", "height.frequency=5", "-f"}), "\"status\": \"baked\""), 4u);
}

TEST(Cli, InputContentNotItsMtimeDecidesWhetherToRebake) {
  fs::path d = scratch("input_hash");
  env_image(d, "in.exr", 32, 32);
  write(d / "job.toml", kSceneJob);
  bake_json(d);
  const auto baked = fs::last_write_time(d / "from_file.exr");
  // touch: a new mtime, the same content
  fs::last_write_time(d / "in.exr", fs::file_time_type::clock::now() + std::chrono::seconds(5));
  EXPECT_EQ(count_of(bake_json(d), "\"status\": \"baked\""), 0u);
  EXPECT_EQ(fs::last_write_time(d / "from_file.exr"), baked);
  // new content under the old mtime
  const auto stamp = fs::last_write_time(d / "in.exr");
  env_image(d, "in.exr", 32, 32, 0.25f);
  fs::last_write_time(d / "in.exr", stamp);
  Outcome dry = run_kiln({"bake", "job.toml", "-n"}, d);
  EXPECT_CONTAINS(dry.out, "from_file: bake (input in.exr changed)");
  std::string after = bake_json(d);
  EXPECT_EQ(count_of(after, "\"status\": \"baked\""), 1u) << after;
  EXPECT_CONTAINS(after, "\"name\": \"from_file\", \"kind\": \"bump\", \"status\": \"baked\"");
}

TEST(Cli, ShardsTogetherWriteExactlyWhatOneBakeWrites) {
  fs::path single = scratch("shard_single");
  env_image(single, "in.exr", 32, 32);
  write(single / "job.toml", kSceneJob);
  bake_json(single);
  const std::vector<std::string> files = {"height.exr", "normals.exr", "from_file.exr", "other.exr"};
  for (int n : {1, 3, 7}) {  // 7: more shards than tasks
    fs::path d = scratch("shards_" + std::to_string(n));
    env_image(d, "in.exr", 32, 32);
    write(d / "job.toml", kSceneJob);
    std::map<std::string, int> writers;
    for (int i = 0; i < n; ++i) {
      std::string out = bake_json(d, {"--shard", std::to_string(i) + "/" + std::to_string(n)});
      for (const auto& f : files)
        if (out.find("\"path\": \"" + (d / f).string() + "\"") != std::string::npos) ++writers[f];
    }
    for (const auto& f : files) {
      EXPECT_EQ(writers[f], 1) << f << " with " << n << " shards";
      EXPECT_TRUE(read_file(d / f) == read_file(single / f)) << f << " with " << n << " shards";
    }
  }
}

TEST(Cli, ShardAutoReadsTheBatchEnginesIndex) {
  fs::path d = scratch("shard_auto");
  env_image(d, "in.exr", 32, 32);
  write(d / "job.toml", kSceneJob);
  // task order: height 0, normals 1, from_file 2, other 3; with 2 shards shard 1 has normals, other
  for (const char* env : {"CI_NODE_INDEX=2 CI_NODE_TOTAL=2", "SLURM_ARRAY_TASK_ID=1 SLURM_ARRAY_TASK_COUNT=2",
                          "JOB_COMPLETION_INDEX=1"}) {
    std::vector<std::string> args = {"bake", "job.toml", "-n", "--shard", "auto"};
    if (std::string(env).rfind("JOB_", 0) == 0) args.insert(args.end(), {"--shard-count", "2"});
    Outcome r = run_kiln(args, d, env);
    EXPECT_EQ(r.code, 0) << env << ": " << r.err;
    EXPECT_CONTAINS(r.out, "from_file: other shard (shard 0 of 2 writes it)");
    EXPECT_CONTAINS(r.out, "height: other shard (shard 0 of 2 writes it)");  // normals evaluates it itself
    EXPECT_CONTAINS(r.out, "other: bake (missing");
  }
  Outcome r = run_kiln({"bake", "job.toml", "--shard", "auto"}, d, "JOB_COMPLETION_INDEX=1");
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "--shard-count");
  r = run_kiln({"bake", "job.toml", "--shard", "2/2"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "--shard 2/2: expected I/N");
}

TEST(Cli, PlanListsTasksWithInputsOutputsAndHashes) {
  fs::path d = scratch("plan");
  env_image(d, "in.exr", 32, 32);
  write(d / "job.toml", kSceneJob);
  Outcome r = run_kiln({"plan", "job.toml", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, "{\"name\": \"normals\", \"kind\": \"bump\", \"action\": \"bake\", \"reason\": \"missing " +
                             (d / "normals.exr").string());
  EXPECT_CONTAINS(r.out, "\"inputs\": [\"height\"]");
  EXPECT_CONTAINS(r.out, "\"files\": [\"" + (d / "in.exr").string() + "\"]");
  bake_json(d);
  r = run_kiln({"plan", "job.toml", "--json"}, d);
  EXPECT_EQ(count_of(r.out, "\"action\": \"up to date\""), 4u);
  // the hash a plan states is the one the output carries
  const auto attrs = kiln::io::read_exr_string_attributes(d / "other.exr");
  for (const auto& [k, v] : attrs) {
    if (k == "kiln:recipeHash") {
      EXPECT_CONTAINS(r.out, "\"hash\": \"" + v + "\"");
    }
  }
}

TEST(Cli, NinjaRebakesThroughTheDepfileAndOtherwiseDoesNothing) {
  ASSERT_EQ(std::system("command -v ninja > /dev/null && command -v cmake > /dev/null"), 0)
      << "cmake and ninja (Debian packages cmake, ninja-build) are needed for this test";
  fs::path d = scratch("ninja");
  fs::create_directories(d / "samples" / "cmake");
  for (const char* f : {"CMakeLists.txt", "textures.toml"})
    fs::copy_file(fs::path(KILN_SOURCE_DIR) / "samples" / "cmake" / f, d / "samples" / "cmake" / f);
  env_image(d / "samples", "height.png.exr", 8, 8);  // unused; keeps the folder like the repository's
  fs::copy_file(fs::path(KILN_SOURCE_DIR) / "samples" / "height.png", d / "samples" / "height.png");
  auto sh = [&](const std::string& cmd) { return run_shell(cmd, d); };
  auto [code, out] = sh("cmake -S samples/cmake -B build -G Ninja -DKILN=" + quote(KILN_BINARY) + " && ninja -C build");
  ASSERT_EQ(code, 0) << out;
  EXPECT_CONTAINS(out, "kiln bake textures.toml");
  const auto normals = fs::last_write_time(d / "build" / "textures" / "ground_normals.exr");
  std::tie(code, out) = sh("ninja -C build");
  EXPECT_EQ(code, 0) << out;
  EXPECT_CONTAINS(out, "no work to do");
  // touching the input runs the bake (Ninja sees a newer file), which rewrites nothing...
  fs::last_write_time(d / "samples" / "height.png", fs::file_time_type::clock::now() + std::chrono::seconds(5));
  std::tie(code, out) = sh("ninja -C build");
  EXPECT_CONTAINS(out, "kiln bake textures.toml");
  EXPECT_EQ(fs::last_write_time(d / "build" / "textures" / "ground_normals.exr"), normals);
  std::tie(code, out) = sh("ninja -C build");  // ...and then Ninja is satisfied (restat)
  EXPECT_CONTAINS(out, "no work to do");
  // new content rebakes it
  env_image(d, "h.exr", 16, 16, 0.5f);
  std::tie(code, out) = sh(quote(KILN_BINARY) + " bump h.exr --map normal -o n.exr --export samples/height.png -q");
  ASSERT_EQ(code, 0) << out;
  fs::last_write_time(d / "samples" / "height.png", fs::file_time_type::clock::now() + std::chrono::seconds(10));
  std::tie(code, out) = sh("ninja -C build");
  EXPECT_CONTAINS(out, "kiln bake textures.toml");
  EXPECT_NE(fs::last_write_time(d / "build" / "textures" / "ground_normals.exr"), normals);
}

TEST(Cli, AKilledBakeLosesNothingAndTheNextOneFinishes) {
  fs::path d = scratch("sigkill");
  write(d / "job.toml",
        "[bake.small]\nkind = \"noise\"\nsize = 32\noutput = \"small.exr\"\n\n"
        "[bake.big]\nkind = \"noise\"\nsize = 4096\noctaves = 2\ncompression = \"zip\"\noutput = \"big.exr\"\n");
  // Start a bake, wait until the big output's temporary exists (it is being written), kill -9.
  const std::string start =
      "cd " + quote(d.string()) + " && (" + quote(KILN_BINARY) + " bake job.toml -q > /dev/null 2>&1 & echo $! > pid)";
  ASSERT_EQ(std::system(start.c_str()), 0);
  bool writing = false;
  for (int i = 0; i < 3000 && !writing; ++i) {
    for (const auto& e : fs::directory_iterator(d))
      writing |= e.path().filename().string().rfind(".big.kiln-tmp-", 0) == 0;
    if (!writing) ::usleep(2000);
  }
  ASSERT_TRUE(writing) << "the bake never started writing big.exr";
  ASSERT_EQ(std::system(("kill -9 $(cat " + quote((d / "pid").string()) + ")").c_str()), 0);
  ::usleep(200000);
  EXPECT_FALSE(fs::exists(d / "big.exr"));                     // never a partial file under its name
  EXPECT_EQ(kiln::io::read_image(d / "small.exr").width, 32);  // the earlier output is whole
  // The next bake finishes the job (small is up to date) and leaves no temporary behind.
  Outcome r = run_kiln({"bake", "job.toml", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out,
                  "\"name\": \"small\", \"kind\": \"noise\", \"status\": \"skipped\", \"action\": \"up to date\"");
  EXPECT_EQ(kiln::io::read_image(d / "big.exr").width, 4096);
  for (const auto& e : fs::directory_iterator(d))
    EXPECT_EQ(e.path().filename().string().find("kiln-tmp"), std::string::npos) << e.path();
}

TEST(Cli, OverlappedEncodingReportsItsTimesAndWritesWhatSequentialEncodingWrites) {
  fs::path a = scratch("overlap"), b = scratch("no_overlap");
  for (const fs::path& d : {a, b}) {
    env_image(d, "in.exr", 32, 32);
    write(d / "job.toml", kSceneJob);
  }
  const std::string overlapped = bake_json(a);
  bake_json(b, {"--no-overlap"});
  for (const char* key : {"\"compute_ms\": ", "\"encode_ms\": ", "\"wait_ms\": "})
    EXPECT_EQ(count_of(overlapped, key), 4u) << key;
  EXPECT_CONTAINS(overlapped, "\"encode_wait_ms\": ");
  for (const char* f : {"height.exr", "normals.exr", "from_file.exr", "other.exr"})
    EXPECT_TRUE(read_file(a / f) == read_file(b / f)) << f;
}

TEST(Cli, PlaceholdersInExportsMustMatchTheirOutputs) {
  fs::path d = scratch("export_placeholders");
  env_image(d, "pano.exr", 64, 32);
  Outcome r = run_kiln({"envmap", "pano.exr", "-o", "f_{face}.exr", "--export", "f_{face}.png"}, d);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_CONTAINS(r.err, "it takes no {face}");
  r = run_kiln({"rd", "--size", "16", "--steps", "5", "-o", "state.exr", "--export", "s_{frame}.png"}, d);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_CONTAINS(r.err, "frames are exported beside frames");
  EXPECT_EQ(listing(d), std::vector<std::string>{"pano.exr"});
}

TEST(Cli, PreviewWritesAnExrAndATonemappedPngAndRefusesBadKeysWritingNothing) {
  fs::path d = scratch("preview");
  env_image(d, "pano.exr", 64, 32);
  Outcome r =
      run_kiln({"preview", "pano.exr", "-o", "p.exr", "--export", "p.png", "--size", "48", "--samples", "1"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto exr = kiln::io::read_image(d / "p.exr");
  EXPECT_EQ(exr.channels, (std::vector<std::string>{"R", "G", "B", "A"}));
  const auto png = kiln::io::read_image(d / "p.png");
  EXPECT_EQ(png.channels.size(), 3u);
  bool has_hash = false;
  for (const auto& [k, v] : kiln::io::read_kiln_attributes(d / "p.png"))
    has_hash |= k == "kiln:recipeHash" && !v.empty();
  EXPECT_TRUE(has_hash);
  const std::string before = read_file(d / "p.exr");
  struct Bad {
    std::vector<std::string> args;
    int code;
    std::string says;
  };
  const std::vector<Bad> bad = {
      {{"--bump_method", "exact"}, 1, "there is no bump"},
      {{"--bump", "pano.exr", "--bump_method", "both"}, 1, "needs height"},
      {{"--samples", "3"}, 1, "must be a square"},
      {{"--camera", "1,2"}, 1, "three numbers"},
      // The view follows from the keys: a key error before any bake (it was exit 3 at the bake).
      {{"--camera", "0,0,0", "--target", "0,0,0"}, 1, "--camera 0,0,0: puts the camera on its target"},
      {{"--camera", "0,5,0"}, 1, "--camera 0,5,0: looks along the up vector (0, 1, 0)"},
      {{"--object", "cube"}, 1, "one of sphere | torus | plane | teapot"},
  };
  for (const auto& b : bad) {
    std::vector<std::string> args = {"preview", "pano.exr", "-o", "p.exr", "-f"};
    args.insert(args.end(), b.args.begin(), b.args.end());
    r = run_kiln(args, d);
    EXPECT_EQ(r.code, b.code) << b.args[0] << ": " << r.err;
    EXPECT_CONTAINS(r.err, b.says);
  }
  r = run_kiln({"preview", "pano.exr", "-o", "p.png"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "must name a .exr file");
  EXPECT_EQ(read_file(d / "p.exr"), before);  // nothing lost
  EXPECT_EQ(listing(d), (std::vector<std::string>{"p.exr", "p.png", "pano.exr"}));
}

TEST(Cli, APngOnlyPreviewIsUpToDateByTheRecipeItCarries) {
  fs::path d = scratch("preview_png");
  env_image(d, "pano.exr", 64, 32);
  write(d / "job.toml",
        "[bake.ball]\nkind = \"preview\"\ninput = \"pano.exr\"\nsize = 32\nsamples = 1\nexport = \"ball.png\"\n");
  Outcome r = run_kiln({"bake", "job.toml", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(d / "ball.png"));
  r = run_kiln({"bake", "job.toml", "-n"}, d);
  EXPECT_CONTAINS(r.out, "ball: up to date");
  r = run_kiln({"bake", "job.toml", "-n", "--set", "ball.size=40"}, d);
  EXPECT_CONTAINS(r.out, "ball: bake (key size changed)");
}

TEST(Cli, PreviewFlagWritesThumbnailsInFalseColourAndAContactSheetOnce) {
  fs::path d = scratch("thumbs");
  write(d / "job.toml",
        "[bake.n]\nkind = \"noise\"\nsize = 64\nfrequency = 4\noutput = \"n.exr\"\n"
        "[bake.d]\nkind = \"bump\"\ninput = \"n\"\noutput = \"d.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml", "--preview", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, "n.thumb.png");
  EXPECT_CONTAINS(r.out, "job.contact.png");
  // Signed noise, shown as is (64 is under the thumbnail size): blue below 0, red above.
  const auto noise = kiln::io::read_image(d / "n.exr");
  const auto thumb = kiln::io::read_image(d / "n.thumb.png");
  ASSERT_EQ(thumb.width, 64);
  int wrong = 0;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      const float v = noise.at(x, y, 0), red = thumb.at(x, y, 0), blue = thumb.at(x, y, 2);
      wrong += (v < -0.05f && !(blue > red)) || (v > 0.05f && !(red > blue));
    }
  EXPECT_EQ(wrong, 0);
  const auto sheet = kiln::io::image_info(d / "job.contact.png");
  EXPECT_GT(sheet.width, 2 * 64);  // two thumbnails side by side
  // Nothing changed: nothing rewritten, thumbnails and sheet included.
  r = run_kiln({"bake", "job.toml", "--preview", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, "\"previews\": []");
}

// Device faults through KILN_INJECT_FAULT (src/kiln/gpu/vk_check.h): a failed allocation, a failed
// pipeline creation and a lost device mid-job each stop the bake with exit 4 and a message naming
// the call; what was written before is whole, and nothing partial or temporary is left.
TEST(Cli, DeviceFaultsAreExit4WithTheCallNamedAndLeaveNoPartialOutput) {
  const std::string job =
      "[bake.a]\nkind = \"noise\"\nsize = 64\noutput = \"a.exr\"\n"
      "[bake.b]\nkind = \"noise\"\nsize = 64\nbasis = \"value\"\noutput = \"b.exr\"\n";  // another kernel
  fs::path clean = scratch("faults_clean");
  write(clean / "job.toml", job);
  ASSERT_EQ(run_kiln({"bake", "job.toml", "-q"}, clean).code, 0);
  struct Fault {
    std::string spec, says;
  };
  for (const Fault& f : {Fault{"vkAllocateMemory:3", "VK_ERROR_OUT_OF_DEVICE_MEMORY"},
                         Fault{"vkCreateComputePipelines:2", "VK_ERROR_INITIALIZATION_FAILED"},
                         Fault{"vkQueueSubmit:2", "VK_ERROR_DEVICE_LOST"}}) {
    fs::path d = scratch("faults");
    write(d / "job.toml", job);
    Outcome r = run_kiln({"bake", "job.toml"}, d, "KILN_INJECT_FAULT=" + f.spec);
    EXPECT_EQ(r.code, 4) << f.spec << ": " << r.err;
    EXPECT_CONTAINS(r.err, f.spec.substr(0, f.spec.find(':')) + " failed: " + f.says);
    for (const auto& name : listing(d)) {
      EXPECT_EQ(name.find("kiln-tmp"), std::string::npos) << f.spec << ": " << name;
      if (name == "a.exr" || name == "b.exr") {  // whatever was written is whole: the clean bake's bytes
        EXPECT_EQ(read_file(d / name), read_file(clean / name)) << f.spec << ": " << name;
      }
    }
  }
}

// lavapipe spends ~30 ms making each pipeline: entries that run one kernel with one specialisation
// share it (gpu::Context::pipeline), so the second creation call, made to fail here, never comes.
TEST(Cli, EntriesOfOneKernelShareItsPipeline) {
  fs::path d = scratch("shared_pipeline");
  write(d / "job.toml",
        "[bake.a]\nkind = \"noise\"\nsize = 64\noutput = \"a.exr\"\n"
        "[bake.b]\nkind = \"noise\"\nsize = 32\nfrequency = 3\noutput = \"b.exr\"\n"
        "[bake.c]\nkind = \"noise\"\nsize = 32\nbasis = \"value\"\noutput = \"c.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml", "a", "b"}, d, "KILN_INJECT_FAULT=vkCreateComputePipelines:2");
  EXPECT_EQ(r.code, 0) << r.err;
  r = run_kiln({"bake", "job.toml", "c", "-f"}, d, "KILN_INJECT_FAULT=vkCreateComputePipelines:1");
  EXPECT_EQ(r.code, 4) << r.err;  // the hook works: the one creation that happens fails
}

// A full disk, simulated by a file-size limit (ulimit -f): the write fails with exit 2 naming the
// file, nothing is left under the output's name or as a temporary, and an earlier output is intact.
TEST(Cli, ADiskFullDuringTheWriteIsExit2AndLosesNothing) {
  fs::path d = scratch("disk_full");
  ASSERT_EQ(run_kiln({"noise", "--size", "32", "-o", "small.exr", "-q"}, d).code, 0);
  const std::string small = read_file(d / "small.exr");
  Outcome r = run_kiln({"noise", "--size", "1024", "-o", "big.exr"}, d, "ulimit -f 200;");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_CONTAINS(r.err, "cannot write");
  EXPECT_CONTAINS(r.err, "big.exr");
  r = run_kiln({"noise", "--size", "1024", "-f", "-o", "small.exr"}, d, "ulimit -f 200;");  // over an existing one
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_EQ(read_file(d / "small.exr"), small);
  EXPECT_EQ(listing(d), (std::vector<std::string>{"small.exr"}));
}

// docs/HARDENING.md's bad-input table, one test per row: each bad job is baked in a folder holding
// an earlier good output (keep.exr) and its inputs; it must exit with the row's code and message,
// leave keep.exr byte for byte, and write nothing else.
struct BadInput {
  std::string what, job;
  int code;
  std::string says;
};

const BadInput kBadInputs[] = {
    {"syntax error", "[bake.a]\nkind = \"noise\"\nsize = [16, 16\n", 1, "job.toml:7:"},
    {"unknown key", "[bake.a]\nkind = \"noise\"\noctave = 3\noutput = \"a.exr\"\n", 1,
     "unknown key 'octave' in bake.a (kind noise) (did you mean 'octaves'?)"},
    {"wrong type", "[bake.a]\nkind = \"noise\"\nsize = \"big\"\noutput = \"a.exr\"\n", 1,
     "job.toml:7:8: error: bake.a.size"},
    {"negative size", "[bake.a]\nkind = \"noise\"\nsize = -5\noutput = \"a.exr\"\n", 1, "integers 1..65536 (got -5)"},
    {"zero size", "[bake.a]\nkind = \"noise\"\nsize = 0\noutput = \"a.exr\"\n", 1, "integers 1..65536 (got 0)"},
    {"huge size", "[bake.a]\nkind = \"noise\"\nsize = 1000000\noutput = \"a.exr\"\n", 1, "(got 1e+06)"},
    {"NaN in a numeric key", "[bake.a]\nkind = \"noise\"\nfrequency = nan\noutput = \"a.exr\"\n", 1,
     "bake.a.frequency must be a finite number (got nan)"},
    {"infinity in a numeric key", "[bake.a]\nkind = \"noise\"\ngain = inf\noutput = \"a.exr\"\n", 1,
     "bake.a.gain must be a finite number (got inf)"},
    {"dependency cycle",
     "[bake.a]\nkind = \"bump\"\ninput = \"b\"\noutput = \"a.exr\"\n[bake.b]\nkind = \"bump\"\ninput = \"a\"\n", 1,
     "cycle"},
    {"input names a missing entry", "[bake.a]\nkind = \"bump\"\ninput = \"keeep\"\noutput = \"a.exr\"\n", 1,
     "names no entry of this job and no file (did you mean the entry 'keep'?)"},
    {"missing input image", "[bake.a]\nkind = \"bump\"\ninput = \"nowhere.png\"\noutput = \"a.exr\"\n", 2,
     "no such file"},
    {"unreadable input image", "[bake.a]\nkind = \"bump\"\ninput = \"garbage.png\"\noutput = \"a.exr\"\n", 2,
     "cannot read"},
    {"truncated input image", "[bake.a]\nkind = \"bump\"\ninput = \"cut.exr\"\noutput = \"a.exr\"\n", 2,
     "past the end of the file"},
    {"image with NaN", "[bake.a]\nkind = \"bump\"\ninput = \"nan.exr\"\noutput = \"a.exr\"\n", 3, "is NaN"},
    {"image with infinity", "[bake.a]\nkind = \"envmap\"\ninput = \"inf.exr\"\noutput = \"a.exr\"\n", 3, "is infinite"},
    {"wrong aspect", "[bake.a]\nkind = \"envmap\"\ninput = \"wide.exr\"\nfrom = \"latlong\"\noutput = \"a.exr\"\n", 3,
     "not 2:1"},
    {"wrong channel count",
     "[bake.a]\nkind = \"preview\"\ninput = \"pano.exr\"\nbump = \"gray.exr\"\nsize = 8\nexport = \"a.png\"\n", 3,
     "a derivative map has two channels"},
    {"unwritable output folder", "[bake.a]\nkind = \"noise\"\nsize = 8\noutput = \"blocker/a.exr\"\n", 2, "blocker"},
    {"output escapes the output folder", "[bake.a]\nkind = \"noise\"\noutput = \"../a.exr\"\n", 1,
     "leaves the output folder"},
    {"one output from two entries", "[bake.a]\nkind = \"noise\"\noutput = \"keep.exr\"\n", 1, "keep.exr"},
    {"ibl of a non-environment", "[bake.a]\nkind = \"ibl\"\ninput = \"wide.exr\"\noutput = \"a_{mip}.exr\"\n", 3,
     "no environment map shape"},
    {"ibl brdf with an input", "[bake.a]\nkind = \"ibl\"\nmap = \"brdf\"\ninput = \"pano.exr\"\noutput = \"a.exr\"\n",
     1, "bake.a.input is not read by map = \"brdf\""},
    {"ibl mips beyond the face size",
     "[bake.a]\nkind = \"ibl\"\ninput = \"pano.exr\"\nsize = 16\nmips = 6\noutput = \"a_{mip}.exr\"\n", 1,
     "at most log2(size) + 1 = 5"},
    {"ibl chain without {mip}", "[bake.a]\nkind = \"ibl\"\ninput = \"pano.exr\"\noutput = \"a.exr\"\n", 1,
     "needs {mip} in its path"},
    {"ibl sh into an EXR", "[bake.a]\nkind = \"ibl\"\nmap = \"sh\"\ninput = \"pano.exr\"\noutput = \"a.exr\"\n", 1,
     "must end in .json"},
    {"pbr preview without its IBL set",
     "[bake.a]\nkind = \"preview\"\ninput = \"pano.exr\"\nmaterial = \"pbr\"\noutput = \"a.exr\"\n", 1,
     "pbr is lit by a baked IBL set: give ibl_specular, ibl_irradiance, ibl_brdf"},
    {"pbr preview naming a non-IBL entry",
     "[bake.n]\nkind = \"noise\"\n[bake.a]\nkind = \"preview\"\ninput = \"pano.exr\"\nmaterial = \"pbr\"\n"
     "ibl_specular = \"n\"\nibl_irradiance = \"n\"\nibl_brdf = \"n\"\noutput = \"a.exr\"\n",
     1, "must name an entry of this job with kind = \"ibl\" and map = \"specular\""},
    {"pbr preview with a one-level chain",
     "[bake.s]\nkind = \"ibl\"\ninput = \"pano.exr\"\nsize = 8\nmips = 1\n[bake.i]\nkind = \"ibl\"\n"
     "map = \"irradiance\"\ninput = \"pano.exr\"\n[bake.b]\nkind = \"ibl\"\nmap = \"brdf\"\n[bake.a]\n"
     "kind = \"preview\"\ninput = \"pano.exr\"\nmaterial = \"pbr\"\nibl_specular = \"s\"\nibl_irradiance = \"i\"\n"
     "ibl_brdf = \"b\"\noutput = \"a.exr\"\n",
     1, "a chain of one level"},
    {"metallic without pbr", "[bake.a]\nkind = \"preview\"\ninput = \"pano.exr\"\nmetallic = 1\noutput = \"a.exr\"\n",
     1, "applies to material = \"pbr\" only"},
    {"ibl without an input", "[bake.a]\nkind = \"ibl\"\nmap = \"irradiance\"\noutput = \"a.exr\"\n", 1,
     "needs an environment"},
    {"curl of cellular noise", "[bake.a]\nkind = \"noise\"\nbasis = \"cellular\"\ncurl = true\noutput = \"a.exr\"\n", 1,
     "job.toml:8:8: error: bake.a.curl needs a smooth potential"},
    {"a cellular key without cellular noise", "[bake.a]\nkind = \"noise\"\njitter = 0.5\noutput = \"a.exr\"\n", 1,
     "bake.a.jitter applies to basis = \"cellular\" (this entry's basis is \"perlin\")"},
    {"warp keys without a warp", "[bake.a]\nkind = \"noise\"\nwarp_octaves = 3\noutput = \"a.exr\"\n", 1,
     "bake.a.warp_octaves applies to a warped noise: set warp_amplitude"},
    {"a tileable warp of a fractional period",
     "[bake.a]\nkind = \"noise\"\ntileable = true\nwarp_amplitude = 1\nwarp_frequency = 2.5\noutput = \"a.exr\"\n", 1,
     "needs the warp's periods to be whole too, but its octave 0 has 2.5 cells across"},
    {"derivatives of cell values",
     "[bake.a]\nkind = \"noise\"\nbasis = \"cellular\"\ncellular = \"cell\"\nderivatives = true\noutput = \"a.exr\"\n",
     1, "bake.a.derivatives has nothing to give for cellular = \"cell\""},
    {"a warp beyond float32's reach",
     "[bake.a]\nkind = \"noise\"\noctaves = 8\nwarp_amplitude = 1000000\noutput = \"a.exr\"\n", 5,
     "bake.a.warp_amplitude moves the last octave's points by up to 1.28e+08 of its cells"},
    {"a warp spanning too many cells",
     "[bake.a]\nkind = \"noise\"\nwarp_amplitude = 1\nwarp_frequency = 8000000\nwarp_octaves = 3\noutput = \"a.exr\"\n",
     5,
     "job.toml:9:16: error: bake.a.warp_octaves reach 1.6e+07 lattice cells across the texture at the warp's octave 1"},
    {"curl of ridged noise", "[bake.a]\nkind = \"noise\"\nfractal = \"ridged\"\ncurl = true\noutput = \"a.exr\"\n", 1,
     "bake.a.curl needs a smooth potential: ridged octaves have a crease"},
    {"unit normalisation of distances",
     "[bake.a]\nkind = \"noise\"\nbasis = \"cellular\"\nnormalize = \"unit\"\noutput = \"a.exr\"\n", 1,
     "cellular distances are not signed"},
    {"a faces stack that is not N x 6N",
     "[bake.a]\nkind = \"envmap\"\ninput = \"pano.exr\"\ninput_layout = \"faces\"\nto = \"latlong\"\noutput = "
     "\"a.exr\"\n",
     3, "pano.exr: is 32x16, which is no faces cube of square faces (a faces cube is N x 6N (six faces stacked))"},
    {"a placeholder the entry does not fill", "[bake.a]\nkind = \"noise\"\noutput = \"a_{frame}.exr\"\n", 1,
     "job.toml:7:10: error: bake.a.output holds {frame}, which this noise entry does not fill (it writes one file)"},
    {"a damaged EXR header (openexr-images' 85-byte fuzz case)",
     "[bake.a]\nkind = \"envmap\"\ninput = \"hostile.exr\"\nsize = 16\noutput = \"a.exr\"\n", 2,
     "hostile.exr: its header attribute \"channels\" declares 538976288 bytes, but the file has 57 bytes after it"},
    {"a deep image", "[bake.a]\nkind = \"bump\"\ninput = \"deep.exr\"\noutput = \"a.exr\"\n", 3,
     "deep.exr is a deep image (deepscanline: any number of samples per pixel); deep images are not supported"},
    {"a layer the input does not have",
     "[bake.a]\nkind = \"envmap\"\ninput = \"layers.exr\"\ninput_layer = \"difuse\"\noutput = \"a.exr\"\n", 3,
     "job.toml:8:15: error: bake.a.input_layer = \"difuse\": "},
    {"channels the input does not have",
     "[bake.a]\nkind = \"bump\"\ninput = \"layers.exr\"\ninput_channels = [\"diffuse.R\", \"Q\"]\noutput = "
     "\"a.exr\"\n",
     3, "layers.exr has no channel \"Q\"; its channels are R, G, B, diffuse.R, diffuse.G, diffuse.B"},
    {"a part the input does not have",
     "[bake.a]\nkind = \"bump\"\ninput = \"layers.exr\"\ninput_part = 1\noutput = \"a.exr\"\n", 3,
     "layers.exr has no part 1: it has one part, 0 (unnamed)"},
    {"a view the input does not have",
     "[bake.a]\nkind = \"bump\"\ninput = \"layers.exr\"\ninput_view = \"left\"\noutput = \"a.exr\"\n", 3,
     "layers.exr holds no views (no multiView attribute)"},
    {"a PNG header larger than its file", "[bake.a]\nkind = \"bump\"\ninput = \"huge.png\"\noutput = \"a.exr\"\n", 2,
     "huge.png: its header declares a 40000x40000 image, more texels than a 69-byte png file can hold"},
    {"a TIFF header larger than its file", "[bake.a]\nkind = \"bump\"\ninput = \"huge.tif\"\noutput = \"a.exr\"\n", 2,
     "huge.tif: its header declares a 50000x50000 image, more texels than a 130-byte tiff (none) file can hold"},
    {"an HDR header larger than its file", "[bake.a]\nkind = \"bump\"\ninput = \"huge.hdr\"\noutput = \"a.exr\"\n", 2,
     "huge.hdr: its header declares a 30000x30000 image, more texels than a 73-byte hdr file can hold"},
    {"an export placeholder the entry does not fill",
     "[bake.a]\nkind = \"rd\"\nsize = 8\nsteps = 2\nevery = 1\noutput = \"a_{frame}.exr\"\nexport = "
     "\"a_{frame}_{mip}.png\"\n",
     1, "bake.a.export holds {mip}, which this rd entry does not fill (its files are named by {frame})"},
};

// The hostile inputs of the table: an OpenEXR fuzz case (openexr-images' Damaged/clusterfuzz-testcase-
// minimized-openexr_exrcheck_fuzzer-5367816090943488, BSD-3-Clause), whose header once made kiln
// allocate 24 GB; a deep image (OpenEXR's DeepScanLineOutputFile); headers of PNG, TIFF and
// Radiance HDR files that declare far more texels than their few bytes hold.
const std::string kFuzzedExr(
    "\x76\x2f\x31\x01\x02\x00\x00\x00\x63\x68\x61\x6e\x6e\x65\x6c\x73\x00\x63\x68\x6c\x69\x73\x74\x00\x20\x20\x20\x20"
    "\x20\x00\x02\x00\x00\x00\x20\x20\x20\x20\x01\x00\x00\x00\x01\x00\x00\x00\x00\x64\x61\x74\x61\x57\x69\x6e\x64\x6f"
    "\x77\x00\x62\x6f\x78\x32\x69\x00\x20\x20\x20\x20\xff\xff\xff\xff\x03\x00\x00\xc0\xff\xff\xff\xff\xfe\xff\xff\x3f"
    "\x00",
    85);

void write_deep_exr(const fs::path& path) {
  Imf::Header header(2, 2);
  header.channels().insert("Z", Imf::Channel(Imf::FLOAT));
  header.setType(Imf::DEEPSCANLINE);
  header.compression() = Imf::NO_COMPRESSION;
  Imf::DeepScanLineOutputFile file(path.c_str(), header);
  std::vector<unsigned> counts(4, 1);
  std::vector<float> depths = {1, 2, 3, 4};
  std::vector<float*> samples = {&depths[0], &depths[1], &depths[2], &depths[3]};
  Imf::DeepFrameBuffer fb;
  fb.insertSampleCountSlice(
      Imf::Slice(Imf::UINT, reinterpret_cast<char*>(counts.data()), sizeof(unsigned), 2 * sizeof(unsigned)));
  fb.insert("Z", Imf::DeepSlice(Imf::FLOAT, reinterpret_cast<char*>(samples.data()), sizeof(float*), 2 * sizeof(float*),
                                sizeof(float)));
  file.setFrameBuffer(fb);
  file.writePixels(2);
}

std::uint32_t crc32(const std::string& bytes) {  // PNG's (ISO 3309) CRC
  std::uint32_t c = 0xffffffffu;
  for (unsigned char b : bytes) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return c ^ 0xffffffffu;
}

std::string big_endian(std::uint32_t v) {
  return {char(v >> 24), char((v >> 16) & 0xff), char((v >> 8) & 0xff), char(v & 0xff)};
}

// A PNG whose IHDR says 40000 x 40000 RGB, with one IDAT of a few bytes (valid CRCs: libpng reads it).
std::string huge_png() {
  auto chunk = [](const std::string& type, const std::string& data) {
    return big_endian(std::uint32_t(data.size())) + type + data + big_endian(crc32(type + data));
  };
  const std::string ihdr = big_endian(40000) + big_endian(40000) + std::string("\x08\x02\x00\x00\x00", 5);
  const std::string idat("\x78\x9c\x63\x60\xa0\x0c\x00\x00\x00\x40\x00\x01", 12);  // zlib of 64 zero bytes
  return std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", ihdr) + chunk("IDAT", idat) + chunk("IEND", "");
}

// A baseline TIFF (no compression) whose IFD says 50000 x 50000 grey, with one strip of 8 bytes.
std::string huge_tiff() {
  auto le = [](std::uint32_t v, int bytes) {
    std::string s;
    for (int i = 0; i < bytes; ++i) s += char((v >> (8 * i)) & 0xff);
    return s;
  };
  const std::vector<std::array<std::uint32_t, 3>> entries = {{256, 4, 50000}, {257, 4, 50000}, {258, 3, 8},
                                                             {259, 3, 1},     {262, 3, 1},     {273, 4, 122},
                                                             {277, 3, 1},     {278, 4, 50000}, {279, 4, 8}};
  std::string t = std::string("II*\0", 4) + le(8, 4) + le(std::uint32_t(entries.size()), 2);
  for (const auto& [tag, type, value] : entries) t += le(tag, 2) + le(type, 2) + le(1, 4) + le(value, 4);
  return t + le(0, 4) + std::string(8, '\0');
}

const std::string kHugeHdr = std::string("#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 30000 +X 30000\n") +
                             std::string("\x02\x02\x75\x30", 4) + std::string(16, '\x01');

// gtest names a failing row by what it is, not by its bytes.
void PrintTo(const BadInput& row, std::ostream* os) { *os << row.what; }

class BadInputMatrix : public testing::TestWithParam<BadInput> {};

// Each row has its exit code and message, and loses nothing: an up-to-date output stays as it
// was, and no file appears or disappears.
TEST_P(BadInputMatrix, HasItsExitCodeAndMessageAndLosesNothing) {
  const std::string keep = "[bake.keep]\nkind = \"noise\"\nsize = 16\noutput = \"keep.exr\"\n";
  const BadInput& row = GetParam();
  fs::path d = scratch("matrix");
  write(d / "job.toml", keep);
  ASSERT_EQ(run_kiln({"bake", "job.toml", "-q"}, d).code, 0);
  const std::string before = read_file(d / "keep.exr");
  kiln::io::Image nan = filled(8, 8, 1, 0.5f), inf = filled(16, 8, 3, 1.0f);
  nan.at(3, 2, 0) = std::numeric_limits<float>::quiet_NaN();
  inf.at(5, 1, 2) = std::numeric_limits<float>::infinity();
  kiln::io::write_exr(d / "nan.exr", nan, {});
  kiln::io::write_exr(d / "inf.exr", inf, {});
  kiln::io::write_exr(d / "wide.exr", filled(30, 20, 3, 1.0f), {});
  kiln::io::write_exr(d / "pano.exr", filled(32, 16, 3, 1.0f), {});
  kiln::io::write_exr(d / "gray.exr", filled(8, 8, 1, 0.0f), {});
  kiln::io::write_exr(d / "full.exr", filled(64, 64, 1, 0.25f), {});
  const std::string full = read_file(d / "full.exr");
  write(d / "cut.exr", full.substr(0, full.size() / 2));
  write(d / "garbage.png", "not an image");
  write(d / "hostile.exr", kFuzzedExr);
  write_deep_exr(d / "deep.exr");
  kiln::io::Image layers = filled(16, 8, 3, 0.5f);
  for (const char* c : {"diffuse.R", "diffuse.G", "diffuse.B"}) layers.channels.emplace_back(c);
  layers.pixels.assign(std::size_t(16) * 8 * 6, 0.5f);
  kiln::io::write_exr(d / "layers.exr", layers, {});
  write(d / "huge.png", huge_png());
  write(d / "huge.tif", huge_tiff());
  write(d / "huge.hdr", kHugeHdr);
  write(d / "blocker", "a file where a folder should be");
  const std::vector<std::string> files = listing(d);
  write(d / "job.toml", keep + row.job);
  Outcome r = run_kiln({"bake", "job.toml"}, d);
  EXPECT_EQ(r.code, row.code) << row.what << ": " << r.err;
  EXPECT_CONTAINS(r.err, row.says) << row.what;
  EXPECT_EQ(read_file(d / "keep.exr"), before) << row.what;
  EXPECT_EQ(listing(d), files) << row.what;
}

INSTANTIATE_TEST_SUITE_P(Cli, BadInputMatrix, testing::ValuesIn(kBadInputs), [](const auto& test) {
  std::string name;
  for (char c : test.param.what) name += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return name;
});

// The memory budget is honoured: lavapipe's device memory is the process's own, so a bake's peak
// resident memory over kiln's start-up is at most its host result (64 MiB here) plus the budget;
// below what the bake needs, it is refused (exit 5) before allocating anything.
#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define KILN_TEST_UNDER_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define KILN_TEST_UNDER_ASAN 1
#endif

TEST(Cli, PeakMemoryStaysWithinTheBudget) {
#ifdef KILN_TEST_UNDER_ASAN
  GTEST_SKIP() << "AddressSanitizer's shadow memory and quarantine inflate resident memory";
#endif
  fs::path d = scratch("budget_rss");
  auto peak_kib = [] {
    rusage u{};
    getrusage(RUSAGE_CHILDREN, &u);
    return double(u.ru_maxrss);
  };
  ASSERT_EQ(run_kiln({"noise", "--size", "16", "-o", "small.exr", "-q"}, d).code, 0);
  const double start = peak_kib();
  Outcome r = run_kiln({"noise", "--size", "4096", "--memory-budget", "40MiB", "-o", "big.exr"}, d);
  EXPECT_EQ(r.code, 5) << r.err;
  EXPECT_CONTAINS(r.err, "over the memory budget of 40.0 MiB");
  EXPECT_LE(peak_kib(), start + 16 * 1024);  // refused before the 64 MiB result was allocated
  r = run_kiln({"noise", "--size", "4096", "--memory-budget", "96MiB", "-o", "big.exr"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  const double used_mib = (peak_kib() - start) / 1024;
  std::printf("peak over start-up: %.1f MiB (result 64 MiB, budget 96 MiB)\n", used_mib);
  EXPECT_LE(used_mib, 64 + 96);
}

// A multi-file entry (mip levels here) whose fourth file cannot be written is refused before any
// is: no levels are left behind, by bake, check and -n alike.
TEST(Cli, AMultiFileEntryWithAnUnwritableFileWritesNone) {
  fs::path d = scratch("multi_file");
  kiln::io::write_exr(d / "pano.exr", filled(64, 32, 3, 1.0f), {});
  fs::create_directories(d / "s_3.exr");
  const std::vector<std::string> before = listing(d);
  Outcome r = run_kiln({"ibl", "pano.exr", "--size", "16", "-o", "s_{mip}.exr"}, d);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_CONTAINS(r.err, "s_3.exr: it is a folder");
  EXPECT_EQ(listing(d), before);
  write(d / "job.toml", "[bake.s]\nkind = \"ibl\"\ninput = \"pano.exr\"\nsize = 16\noutput = \"s_{mip}.exr\"\n");
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"check", "job.toml"}, std::vector<std::string>{"bake", "job.toml", "-n"},
        std::vector<std::string>{"bake", "job.toml"}}) {
    r = run_kiln(args, d);
    EXPECT_EQ(r.code, 2) << args[0] << ": " << r.err;
    EXPECT_CONTAINS(
        r.err, "job.toml:5:10: error: bake.s.output cannot write " + (d / "s_3.exr").string() + ": it is a folder");
  }
  fs::remove(d / "job.toml");
  EXPECT_EQ(listing(d), before);
}

// `samples` set the GGX sample count of an earlier method; a job that still sets it bakes the
// same chain as one that does not (the key has no effect), and is told so.
TEST(Cli, TheRetiredSamplesKeyWarnsAndChangesNothing) {
  fs::path d = scratch("ibl_samples");
  kiln::io::write_exr(d / "pano.exr", filled(64, 32, 3, 1.0f), {});
  Outcome r = run_kiln({"ibl", "pano.exr", "--size", "8", "--samples", "64", "-o", "a_{mip}.exr"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.err, "warning: --samples 64: has no effect");
  r = run_kiln({"ibl", "pano.exr", "--size", "8", "-o", "b_{mip}.exr"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("has no effect"), std::string::npos) << r.err;
  for (int m = 1; m < 4; ++m) {
    const auto a = kiln::io::read_image(d / ("a_" + std::to_string(m) + ".exr"));
    const auto b = kiln::io::read_image(d / ("b_" + std::to_string(m) + ".exr"));
    EXPECT_EQ(a.pixels, b.pixels) << "level " << m;
  }
}

// One-shot commands all name their entry after the command: a second `kiln ibl` in the folder
// must not take the first one's levels for its own stale parts (a trial found it removing them:
// {mip} matched "0_tiny", and the entry name matched).
TEST(Cli, AOneShotLeavesAnotherOneShotsFilesAlone) {
  fs::path d = scratch("one_shots");
  kiln::io::write_exr(d / "pano.exr", filled(64, 32, 3, 1.0f), {});
  Outcome r = run_kiln({"ibl", "pano.exr", "--size", "8", "-o", "spec_{mip}_tiny.exr"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  r = run_kiln({"ibl", "pano.exr", "--size", "8", "--map", "irradiance", "-o", "spec_irr.exr"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  const std::vector<std::string> before = listing(d);
  r = run_kiln({"ibl", "pano.exr", "--size", "8", "-o", "spec_{mip}.exr"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err.find("removed"), std::string::npos) << r.err;
  for (const std::string& f : before) EXPECT_TRUE(fs::exists(d / f)) << f;
  // Its own levels it still tidies: a chain made shorter removes the levels it no longer makes.
  r = run_kiln({"ibl", "pano.exr", "--size", "8", "--mips", "2", "-o", "spec_{mip}.exr"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(fs::exists(d / "spec_3.exr"));
  EXPECT_TRUE(fs::exists(d / "spec_3_tiny.exr"));
}

// An output's bytes say what it is, not where it is: the same recipe under two names and folders
// gives the same file, and the copy is up to date where it lands (what a shared cache needs).
TEST(Cli, OutputsDoNotDependOnTheirNameOrFolder) {
  fs::path d = scratch("name_free");
  Outcome r = run_kiln({"noise", "--size", "32", "--octaves", "2", "-o", "a.exr"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  r = run_kiln({"noise", "--size", "32", "--octaves", "2", "-o", "sub/b.exr"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(read_file(d / "a.exr"), read_file(d / "sub" / "b.exr"));
  fs::create_directories(d / "h");
  write(d / "h" / "job.toml",
        "[bake.n]\nkind = \"noise\"\nsize = 32\noutput = \"n.exr\"\n"
        "[bake.d]\nkind = \"bump\"\ninput = \"n\"\nmap = \"normal\"\noutput = \"maps/d.exr\"\n"
        "export = \"maps/d.png\"\n");
  for (const char* out : {"one", "two/deeper"}) {
    r = run_kiln({"bake", "h/job.toml", "-o", out}, d);
    ASSERT_EQ(r.code, 0) << r.err;
  }
  for (const char* file : {"n.exr", "maps/d.exr", "maps/d.png"})
    EXPECT_EQ(read_file(d / "one" / file), read_file(d / "two" / "deeper" / file)) << file;
  // A file copied from another folder is current where it lands: its recipe is its content's.
  fs::remove(d / "two" / "deeper" / "n.exr");
  fs::copy_file(d / "one" / "n.exr", d / "two" / "deeper" / "n.exr");
  r = run_kiln({"bake", "h/job.toml", "-o", "two/deeper", "-n"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, "n: up to date");
  EXPECT_CONTAINS(r.out, "d: up to date");
}

// --json promises a report on every exit: an interrupted bake's too (a trial found stdout empty),
// with what it did before the signal; the process still ends by the signal (130 to the shell).
TEST(Cli, AnInterruptedBakeStillReportsInJson) {
  fs::path d = scratch("interrupted_json");
  // A long simulation: it stops between its steps, within a moment of the signal. SIGINT once
  // its entry has started (not after a fixed time: a loaded machine, the validation layer on, may
  // take seconds to get there; a signal before is answered by the signal handler's own report).
  // The script becomes kiln (exec), so that the signal reaches it as a shell's Ctrl-C would: a
  // job sh starts in the background ignores SIGINT. Its stderr goes to err.txt, which is watched.
  std::ofstream(d / "int_when_started.sh")
      << "(i=0; while ! grep -q '\"event\": \"start\"' err.txt 2>/dev/null && [ $i -lt 1200 ]; do sleep 0.05; "
         "i=$((i + 1)); done; sleep 0.2; kill -INT $$) &\n"
         "exec \"$@\" 2> err.txt\n";
  Outcome r = run_kiln({"rd", "--size", "256", "--steps", "10000000", "-o", "big.exr", "--json", "--progress", "json"},
                       d, "sh int_when_started.sh");
  const std::string err = read_file(d / "err.txt");
  EXPECT_EQ(r.code, 130) << err;
  EXPECT_CONTAINS(r.out, "\"status\": \"interrupted\"");
  EXPECT_CONTAINS(r.out, "\"interrupted\": true");
  EXPECT_CONTAINS(err, "kiln: interrupted by SIGINT");
  EXPECT_FALSE(fs::exists(d / "big.exr"));
}

// A job interrupted between entries reports what it wrote: the entries that finished are whole,
// listed with their files, and the one the signal stopped wrote nothing.
TEST(Cli, AnInterruptedJobReportsTheFilesItWrote) {
  fs::path d = scratch("interrupted_job");
  std::ofstream(d / "job.toml") << "[bake.a]\nkind = \"noise\"\nsize = 64\noutput = \"a.exr\"\n"
                                   "[bake.b]\nkind = \"rd\"\nsize = 256\nsteps = 10000000\noutput = \"b.exr\"\n"
                                   "[bake.c]\nkind = \"noise\"\nsize = 64\noutput = \"c.exr\"\n";
  // SIGTERM once a.exr is in place and b runs (not after a fixed time: a loaded machine may take
  // longer than that to start).
  std::ofstream(d / "term_after_a.sh") << "\"$@\" & pid=$!\ni=0\n"
                                          "while [ ! -e a.exr ] && [ $i -lt 1200 ]; do sleep 0.05; i=$((i + 1)); done\n"
                                          "sleep 0.5\nkill -TERM $pid\nwait $pid\n";
  Outcome r = run_kiln({"bake", "job.toml", "--json"}, d, "sh term_after_a.sh");
  fs::remove(d / "term_after_a.sh");
  EXPECT_EQ(r.code, 143) << r.err;
  EXPECT_CONTAINS(r.out, "{\"name\": \"a\", \"kind\": \"noise\", \"status\": \"baked\"");
  EXPECT_CONTAINS(r.out, "\"outputs\": [{\"path\": \"" + (d / "a.exr").string() + "\"");
  EXPECT_CONTAINS(r.out, "{\"name\": \"b\", \"kind\": \"rd\", \"status\": \"interrupted\"");
  EXPECT_CONTAINS(r.out, "{\"name\": \"c\", \"kind\": \"noise\", \"status\": \"not reached\"");
  EXPECT_CONTAINS(r.err, "kiln: wrote " + (d / "a.exr").string());  // --json keeps the wrote lines
  EXPECT_EQ(kiln::io::read_image(d / "a.exr").width, 64);
  EXPECT_FALSE(fs::exists(d / "b.exr"));
  EXPECT_EQ(listing(d), (std::vector<std::string>{"a.exr", "job.toml"}));  // no temporary of b left
}

// A one-shot has no -n: say where dry runs are, not CLI11's "argument was not expected".
TEST(Cli, AOneShotDryRunFlagSaysWhereDryRunsAre) {
  fs::path d = scratch("oneshot_n");
  Outcome r = run_kiln({"noise", "-n", "-o", "a.exr"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "unknown option -n for `kiln noise` (a dry run is `kiln bake JOB -n`");
  EXPECT_FALSE(fs::exists(d / "a.exr"));
  r = run_kiln({"noise", "--warp-amplitude", "1", "-o", "a.exr"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "unknown option --warp-amplitude for `kiln noise` (did you mean --warp_amplitude?)");
}

// A usage error names the command the argument was given to, as CLI11 placed it: an option before
// the command it belongs to is the outer command's, and a value an option took is no stray.
TEST(Cli, UsageErrorsNameTheCommandTheArgumentWasGivenTo) {
  fs::path d = scratch("usage_errors");
  Outcome r = run_kiln({"cache", "--cache", "c", "prune", "--max-siz", "1"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "kiln: error: unknown option --max-siz for `kiln cache prune` (did you mean --max-size?)\n");
  r = run_kiln({"cache", "--json", "stats", "--cache", "c"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "unknown option --json for `kiln cache`\n");
  r = run_kiln({"--quiet", "noise", "-o", "n.exr"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "unknown option --quiet for `kiln`\n");
  r = run_kiln({"bake", "job.toml", "-x"}, d);  // no one-shot's hint: bake has -n
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "unknown option -x for `kiln bake`\n");
  r = run_kiln({"noise", "-qx", "-o", "n.exr"}, d);  // -q, then the unknown -x
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "unknown option -x for `kiln noise`\n");
  r = run_kiln({"noise", "--output", "--xyz", "extra"}, d);  // --xyz is the output's name
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "The following argument was not expected: extra");
  // A command that is none: the commands there are, and the nearest; --help does not hide it.
  r = run_kiln({"frobnicate"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err,
                  "kiln: error: unknown command 'frobnicate'; the commands are bake, plan, check, devices, noise,");
  EXPECT_CONTAINS(r.err, "Run `kiln --help` for the commands.");
  r = run_kiln({"nosie", "--help"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "unknown command 'nosie' (did you mean 'noise'?)");
  r = run_kiln({"--json", "nosie"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.out, "\"error\": \"unknown command 'nosie' (did you mean 'noise'?)");
  r = run_kiln({"cache", "--bogus", "frob"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "unknown command 'frob' for `kiln cache`; its commands are stats, prune\n");
  r = run_kiln({"cache", "--cache", "c", "--max-size", "1", "prune"}, d);  // prune's option, given to cache
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "unknown option --max-size for `kiln cache`\n");
  // A flag followed by a word: the word taken as the INPUT too; a repeated option by either name.
  r = run_kiln({"bump", "--fold", "false", "h.exr", "-o", "b.exr"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "--fold false: --fold takes no separate value; write --fold, --no-fold or --fold=false");
  r = run_kiln({"cache", "prune", "--json", "false", "--cache", "c"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "--json false: --json takes no separate value");
  r = run_kiln({"noise", "-o", "a.exr", "-o", "b.exr"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "kiln: error: --output is given more than once; give it once\n");
  r = run_kiln({"noise", "-o", "n.exr", "--cache", "a", "--cache", "b", "--size"}, d);  // --cache may repeat
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "kiln: error: --size: 1 required N|W,H missing\n");
  // Options that may be given many times (--set, the targets) are not blamed for another's
  // missing value.
  std::ofstream(d / "job.toml") << "[bake.a]\nkind = \"noise\"\noutput = \"a.exr\"\n";
  r = run_kiln({"bake", "job.toml", "a", "a", "--set", "a.size=8", "--set", "a.octaves=2", "-j"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "kiln: error: --threads: 1 required");
  EXPECT_EQ(r.err.find("more than once"), std::string::npos) << r.err;
  fs::remove(d / "job.toml");  // the folder is checked below for anything kiln wrote
  r = run_kiln({"--version"}, d);
  EXPECT_EQ(r.code, 0);
  EXPECT_FALSE(r.out.empty());
  EXPECT_TRUE(listing(d).empty());
}

// A --set over a job file may switch a feature off: --set N.warp_amplitude=0 on a warped entry,
// --set N.basis=value on a cellular one, without the file's now inert keys being refused. The
// file's own conflicting keys still are.
TEST(Cli, SetCanSwitchWarpAndCellularNoiseOff) {
  fs::path d = scratch("switch_off");
  write(d / "job.toml",
        "[bake.w]\nkind = \"noise\"\nsize = 16\nwarp_amplitude = 1\nwarp_frequency = 3\noutput = \"w.exr\"\n"
        "[bake.c]\nkind = \"noise\"\nsize = 16\nbasis = \"cellular\"\njitter = 0.5\noutput = \"c.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml", "--set", "w.warp_amplitude=0", "--set", "c.basis=value", "-q"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  write(d / "bad.toml", "[bake.c]\nkind = \"noise\"\nsize = 16\nbasis = \"value\"\njitter = 0.5\noutput = \"c.exr\"\n");
  r = run_kiln({"check", "bad.toml"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "bake.c.jitter applies to basis = \"cellular\"");
}

// A bump map fuses a noise entry only for its Y: channel 1 of a derivatives entry is read as the
// image it is (a trial found the channel ignored).
TEST(Cli, ABumpOfAnotherChannelOfANoiseEntryReadsThatChannel) {
  fs::path d = scratch("bump_channel");
  write(d / "job.toml",
        "[bake.n]\nkind = \"noise\"\nsize = 32\nderivatives = true\n"
        "[bake.y]\nkind = \"bump\"\ninput = \"n\"\noutput = \"y.exr\"\n"
        "[bake.u]\nkind = \"bump\"\ninput = \"n\"\nchannel = 1\noutput = \"u.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml", "-q"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  r = run_kiln({"plan", "job.toml"}, d);
  const auto y = kiln::io::read_image(d / "y.exr"), u = kiln::io::read_image(d / "u.exr");
  EXPECT_NE(y.pixels, u.pixels);
  EXPECT_NE(kiln::io::read_exr_string_attributes(d / "y.exr").size(), 0u);
}

// --progress json: a JSON object per line on stderr as each baked task starts and ends (CI log
// parsers), in the bake's order; a failing task's end carries its exit code and error.
TEST(Cli, ProgressJsonWritesALinePerTaskStartAndEnd) {
  fs::path d = scratch("progress_json");
  write(d / "job.toml",
        "[bake.n]\nkind = \"noise\"\nsize = 16\noutput = \"n.exr\"\n"
        "[bake.b]\nkind = \"bump\"\ninput = \"n\"\noutput = \"b.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml", "--progress", "json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  std::vector<std::string> events;
  for (const auto& line : kiln::split(r.err, '\n'))
    if (!line.empty() && line[0] == '{') events.push_back(line);
  ASSERT_EQ(events.size(), 4u) << r.err;
  EXPECT_CONTAINS(events[0], "{\"event\": \"start\", \"task\": \"n\", \"kind\": \"noise\", \"step\": 1, \"steps\": 2}");
  EXPECT_CONTAINS(events[1], "{\"event\": \"end\", \"task\": \"n\", \"status\": \"done\", \"wall_ms\": ");
  EXPECT_CONTAINS(events[2], "\"task\": \"b\", \"kind\": \"bump\", \"step\": 2");
  EXPECT_CONTAINS(events[3], "{\"event\": \"end\", \"task\": \"b\", \"status\": \"done\"");
  // A failure: the task's end says so.
  kiln::io::Image bad = filled(8, 8, 1, 0.5f);
  bad.pixels[10] = std::nanf("");
  kiln::io::write_exr(d / "nan.exr", bad, {});
  write(d / "bad.toml", "[bake.b]\nkind = \"bump\"\ninput = \"nan.exr\"\noutput = \"b2.exr\"\n");
  r = run_kiln({"bake", "bad.toml", "--progress", "json"}, d);
  EXPECT_EQ(r.code, 3);
  EXPECT_CONTAINS(r.err, "{\"event\": \"end\", \"task\": \"b\", \"status\": \"failed\", \"exit_code\": 3, \"error\": ");
  r = run_kiln({"bake", "job.toml", "--progress", "jsn"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "--progress");
}

// The script registers itself: `source <(kiln completion bash)` is all a user does (a trial found
// it defined the function and never told bash to call it).
TEST(Cli, TheBashCompletionScriptRegistersItself) {
  const fs::path d = scratch("completion_registered");
  const auto [code, out] =
      run_shell(kiln::concat("bash -c 'source <(", quote(KILN_BINARY), " completion bash); complete -p kiln'"), d);
  EXPECT_EQ(code, 0) << out;
  EXPECT_CONTAINS(out, "complete -F _kiln kiln");
}

// `kiln completion bash` completes from kiln's own tables: commands, a kind's options and an
// enum key's words (from its schema), kiln cache's subcommands, kiln bench's suites, a job file's
// entries as bake targets, and --set NAME.KEY=VALUE from that file's entries, their kinds' keys
// and a key's words. Run in bash the way bash runs it: COMP_WORDS and COMP_CWORD set, the
// function called, COMPREPLY read; --set's value both as one word (zsh) and as bash splits it at
// its = (COMP_WORDBREAKS): NAME.KEY, =, VALUE.
const char* kCompletionJob =
    "[job]\nformat = \"half\"\n\n[bake.ground]\nkind = \"noise\"   # the terrain\n\n[bake.rock]\nkind = 'bump'\n"
    "input = \"ground\"\n";
const char* kCompletionCases =
    "offer kiln noi\noffer kiln noise --fractal ''\noffer kiln noise --warp\noffer kiln ibl --map ''\n"
    "offer kiln bake job.toml r\noffer kiln bake job.toml --progress j\noffer kiln completion ''\n"
    "offer kiln cache ''\noffer kiln cache --cache /tmp st\noffer kiln cache prune --\noffer kiln bench ''\n"
    "offer kiln bench i\noffer kiln bake job.toml --set ''\noffer kiln bake job.toml --set gr\n"
    "offer kiln bake job.toml --set ground.oct\noffer kiln plan job.toml --set rock.fil\n"
    "offer kiln bake job.toml --set rock.filter=so\noffer kiln bake job.toml --set rock.filter = s\n"
    "offer kiln check job.toml --set rock.filter =\noffer kiln bake job.toml --set job.comp\n"
    "offer kiln bake job.toml --set ground.fractal=\noffer kiln noise --size ''\n"
    "offer kiln verify job.toml r\noffer kiln verify job.toml --set gr\n";
const std::vector<std::string> kCompletionWants = {
    "noise",
    "fbm turbulence ridged",
    "--warp_amplitude --warp_frequency --warp_octaves",
    "specular irradiance sh brdf",
    "rock",
    "json",
    "bash zsh fish",
    "stats prune",
    "stats",
    "--cache --help --json --max-size",
    "noise bump envmap ibl rd preview all",
    "ibl",
    "ground. rock. job.",
    "ground.",
    "ground.octaves=",
    "rock.filter=",
    "rock.filter=sobel",
    "sobel scharr spectral",
    "central central4 sobel scharr spectral",
    "job.compression=",
    "ground.fractal=fbm ground.fractal=turbulence ground.fractal=ridged",
    "",         // a value of its own (an integer): nothing offered, not file names
    "rock",     // kiln verify's targets, as kiln bake's
    "ground.",  // and its --set
};

TEST(Cli, BashCompletionOffersCommandsKeysWordsAndTheJobsEntries) {
  fs::path d = scratch("completion");
  Outcome r = run_kiln({"completion", "bash"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  write(d / "kiln.bash", r.out);
  write(d / "job.toml", kCompletionJob);
  write(d / "try.sh",
        kiln::concat("source kiln.bash\n"
                     "offer() { COMP_WORDS=(\"$@\"); COMP_CWORD=$(( ${#COMP_WORDS[@]} - 1 )); COMPREPLY=(); "
                     "_kiln; echo \"${COMPREPLY[*]}\"; }\n",
                     kCompletionCases));
  const auto [code, out] = run_shell("bash try.sh", d);
  ASSERT_EQ(code, 0) << out;
  const auto lines = kiln::split(out, '\n');
  ASSERT_GE(lines.size(), kCompletionWants.size()) << out;
  for (std::size_t i = 0; i < kCompletionWants.size(); ++i) EXPECT_EQ(lines[i], kCompletionWants[i]) << "case " << i;
}

// zsh runs the bash script through its bashcompinit, under `emulate sh`, with no compopt: the
// script registers `complete -o nospace` there and adds the space itself after every reply that
// ends a word (not after NAME. or NAME.KEY=). bashcompinit's compgen leaves the filtering by what
// is typed to zsh's own matching, so each reply here is the full list, which holds the bash one.
TEST(Cli, ZshCompletionIsTheBashOneWithItsSpacesSaid) {
  fs::path d = scratch("completion_zsh");
  Outcome r = run_kiln({"completion", "zsh"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("#compdef kiln\nautoload -U +X bashcompinit && bashcompinit\n", 0), 0u);
  EXPECT_CONTAINS(r.out, "complete -o nospace -F _kiln_zsh kiln\n");
  if (run_shell("command -v zsh", d).first != 0) GTEST_SKIP() << "zsh is not installed (apt-get install zsh)";
  write(d / "_kiln", r.out);
  write(d / "job.toml", kCompletionJob);
  write(d / "try.zsh",
        kiln::concat("autoload -U compinit && compinit -u -D\nsource ./_kiln\n"
                     "offer() { COMP_WORDS=(\"$@\"); COMP_CWORD=$(( ${#COMP_WORDS[@]} - 1 )); COMPREPLY=(); "
                     "emulate sh -c _kiln_zsh; print -r -- \"${(j:|:)COMPREPLY}\"; }\n",
                     kCompletionCases));
  const auto [code, out] = run_shell("zsh -f try.zsh", d);
  ASSERT_EQ(code, 0) << out;
  const auto lines = kiln::split(out, '\n');
  ASSERT_GE(lines.size(), kCompletionWants.size()) << out;
  for (std::size_t i = 0; i < kCompletionWants.size(); ++i) {
    const std::vector<std::string> offered = kiln::split(lines[i], '|');
    for (const auto& want : kiln::split(kCompletionWants[i], ' ')) {
      if (want.empty()) continue;
      const bool continues = want.back() == '.' || want.back() == '=';
      EXPECT_NE(std::find(offered.begin(), offered.end(), continues ? want : want + " "), offered.end())
          << "case " << i << ": " << want << " in " << lines[i];
    }
  }
}

// fish: `kiln completion fish` is a script of fish's own `complete` commands and functions (as
// `fish --no-execute` parses it), and `complete -C` gives the same words as bash for each case.
TEST(Cli, FishCompletionOffersWhatBashOffers) {
  fs::path d = scratch("completion_fish");
  Outcome r = run_kiln({"completion", "fish"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, "complete -c kiln -n '__fish_use_subcommand' -a bake -d 'bake a job file'\n");
  EXPECT_CONTAINS(r.out, "complete -c kiln -n '__kiln_is noise' -l fractal -d ");
  EXPECT_EQ(r.out.find("COMPREPLY"), std::string::npos);  // nothing of bash's
  if (run_shell("command -v fish", d).first != 0) GTEST_SKIP() << "fish is not installed (apt-get install fish)";
  write(d / "kiln.fish", r.out);
  write(d / "job.toml", kCompletionJob);
  auto [code, out] = run_shell("fish --no-execute kiln.fish", d);
  ASSERT_EQ(code, 0) << out;
  struct Case {
    std::string line, want;  // the words, one per line, as fish sorts them (descriptions cut off)
  };
  const std::vector<Case> cases = {
      {"kiln cache ", "prune stats"},
      {"kiln cache --cache /tmp st", "stats"},
      {"kiln bench ", "all bump envmap ibl noise preview rd"},
      {"kiln bake job.toml --set ", "ground. job. rock."},
      {"kiln bake job.toml --set ground.oct", "ground.octaves="},
      {"kiln bake job.toml --set rock.filter=s", "rock.filter=scharr rock.filter=sobel rock.filter=spectral"},
      {"kiln bake job.toml r", "rock"},
      {"kiln noise --fractal ", "fbm ridged turbulence"},
      {"kiln completion ", "bash fish zsh"},
  };
  for (const Case& c : cases) {
    std::tie(code, out) =
        run_shell(kiln::concat("fish -c ", quote(kiln::concat("source kiln.fish; complete -C ", quote(c.line)))), d);
    ASSERT_EQ(code, 0) << out;
    std::vector<std::string> words;
    for (const auto& line : kiln::split(out, '\n'))
      if (!line.empty()) words.push_back(line.substr(0, line.find('\t')));
    std::string said;
    for (const auto& w : words) said += (said.empty() ? "" : " ") + w;
    EXPECT_EQ(said, c.want) << c.line;
  }
}

// Placeholders only where the entry fills them ({face}, {frame}, {mip}: else a file would be
// named n_{frame}.exr), and output extensions in any case (.EXR, .Png, .JSON), written as the
// lower-case ones are and up to date by the same recipe.
TEST(Cli, UnfilledPlaceholdersAreRefusedAndExtensionsAreTakenInAnyCase) {
  fs::path d = scratch("placeholders");
  env_image(d, "pano.exr", 64, 32);
  const auto before = listing(d);
  struct Case {
    std::vector<std::string> args;
    std::string says;
  };
  for (const Case& c : std::vector<Case>{
           {{"noise", "--size", "8", "-o", "n_{frame}.exr"},
            "-o n_{frame}.exr: holds {frame}, which this noise entry does not fill (it writes one file)"},
           {{"bump", "pano.exr", "--map", "normal", "-o", "b.exr", "--export", "b_{face}.png"},
            "--export b_{face}.png: holds {face}, which this bump entry does not fill"},
           {{"envmap", "pano.exr", "--size", "8", "-o", "c_{face}_{mip}.exr"},
            "holds {mip}, which this envmap entry does not fill (its files are named by {face})"},
           {{"ibl", "pano.exr", "--map", "irradiance", "--size", "4", "-o", "i_{mip}.exr"},
            "holds {mip}, but map = \"irradiance\" has no levels"},  // the kind's own check says more
       }) {
    Outcome r = run_kiln(c.args, d);
    EXPECT_EQ(r.code, 1) << c.args[0] << ": " << r.err;
    EXPECT_CONTAINS(r.err, c.says);
  }
  EXPECT_EQ(listing(d), before);

  Outcome r = run_kiln({"bump", "pano.exr", "--map", "normal", "-o", "n.EXR", "--export", "n.Png"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(kiln::io::is_exr(d / "n.EXR"));
  EXPECT_EQ(read_file(d / "n.Png").substr(1, 3), "PNG");
  EXPECT_EQ(kiln::io::read_image(d / "n.Png").width, 64);
  r = run_kiln({"bump", "pano.exr", "--map", "normal", "-o", "n.EXR", "--export", "n.Png"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.err, "up to date");  // its recipe read back from both files
  r = run_kiln({"ibl", "pano.exr", "--map", "sh", "-o", "sh.JSON"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(read_file(d / "sh.JSON"), "\"order\": 2");
  r = run_kiln({"noise", "-o", "n.jpg"}, d);
  EXPECT_EQ(r.code, 1) << r.err;
  EXPECT_CONTAINS(r.err, "must name a .exr file (got 'n.jpg')");
}

// `kiln man`: a man page from the same help text: every command, every option of a kind, the exit
// codes; hyphens escaped, as roff wants them.
TEST(Cli, TheManPageHasEveryCommandAndOption) {
  fs::path d = scratch("man");
  Outcome r = run_kiln({"man"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.rfind(".TH KILN 1 ", 0), 0u);
  for (const char* command : {"bake", "plan", "check", "devices", "bench", "noise", "bump", "envmap", "rd", "ibl",
                              "preview", "completion", "man", "verify", "cache", "cache stats", "cache prune"})
    EXPECT_CONTAINS(r.out, kiln::concat(".SS \"kiln ", command, "\"\n"));
  for (const char* variable : {"KILN_DEVICE", "KILN_MEMORY_BUDGET", "KILN_CACHE", "KILN_CACHE_MAX_SIZE",
                               "KILN_CACHE_TIMEOUT", "SSL_CERT_FILE", "KILN_MODULE_DIR"})
    EXPECT_CONTAINS(r.out, kiln::concat(".TP\n.B ", variable, "\n"));
  EXPECT_CONTAINS(r.out, "129, 130, 143 stopped by SIGHUP, SIGINT (Ctrl\\-C) or SIGTERM");
  for (const char* option : {"\\-\\-warp_amplitude NUMBER", "\\-\\-basis WORD", "\\-\\-progress TEXT"})
    EXPECT_CONTAINS(r.out, option);
  EXPECT_CONTAINS(r.out, ".SH EXIT STATUS\nExit codes: 0 success, 1 bad command line or job file");
}

// OpenImageIO costs some 250 shared libraries at start-up: kiln loads its module (kiln-oiio.so)
// only to read or write a format other than EXR. The dynamic linker's own log says what was loaded.
TEST(Cli, OnlyNonExrFilesLoadOpenImageIO) {
  fs::path d = scratch("lazy_oiio");
  auto loads_oiio = [&](const std::vector<std::string>& args) {
    Outcome r = run_kiln(args, d, "LD_DEBUG=files LD_DEBUG_OUTPUT=" + quote((d / "ld").string()));
    EXPECT_EQ(r.code, 0) << r.err;
    bool loaded = false;
    for (const auto& e : fs::directory_iterator(d))
      if (e.path().filename().string().rfind("ld.", 0) == 0) {
        loaded = loaded || read_file(e.path()).find("libOpenImageIO") != std::string::npos;
        fs::remove(e.path());
      }
    return loaded;
  };
  EXPECT_FALSE(loads_oiio({"--version"}));
  EXPECT_FALSE(loads_oiio({"noise", "--size", "32", "-o", "n.exr", "-q"}));
  EXPECT_FALSE(loads_oiio({"bump", "n.exr", "--map", "normal", "-o", "b.exr", "-q"}));
  write(d / "job.toml", "[bake.b]\nkind = \"bump\"\ninput = \"n.exr\"\nmap = \"normal\"\noutput = \"j.exr\"\n");
  EXPECT_FALSE(loads_oiio({"bake", "job.toml", "-q"}));
  EXPECT_FALSE(loads_oiio({"plan", "job.toml"}));
  EXPECT_FALSE(loads_oiio({"check", "job.toml"}));
  // The negative control: a PNG export does load it, so the log above would have shown it.
  write(d / "png.toml", "[bake.p]\nkind = \"bump\"\ninput = \"n.exr\"\nmap = \"normal\"\nexport = \"p.png\"\n");
  EXPECT_TRUE(loads_oiio({"bake", "png.toml", "-q"}));
  EXPECT_FALSE(loads_oiio({"bake", "png.toml", "-q"}));  // up to date: its recipe is read without OIIO
}

// Without its OpenImageIO module kiln still bakes EXR, and a job with a PNG export is refused
// before anything is baked, by check, -n and the bake alike, with the module and where kiln
// looked named; nothing is written, not even the entry's EXR.
TEST(Cli, AMissingImageModuleRefusesPngExportsBeforeBaking) {
  fs::path d = scratch("no_module");
  fs::create_directories(d / "empty");
  const std::string env = "KILN_MODULE_DIR=" + quote((d / "empty").string());
  write(d / "job.toml",
        "[bake.n]\nkind = \"noise\"\nsize = 32\noutput = \"n.exr\"\n\n"
        "[bake.b]\nkind = \"bump\"\ninput = \"n\"\nmap = \"normal\"\noutput = \"b.exr\"\nexport = \"b.png\"\n");
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"check", "job.toml"}, {"bake", "job.toml", "-n"}, {"bake", "job.toml"}}) {
    Outcome r = run_kiln(args, d, env);
    EXPECT_EQ(r.code, 2) << args[0] << r.err;
    EXPECT_CONTAINS(r.err, "kiln-oiio.so is not installed");
    EXPECT_CONTAINS(r.err, (d / "empty").string());
    EXPECT_EQ(listing(d), (std::vector<std::string>{"empty", "job.toml"}));
  }
  EXPECT_EQ(run_kiln({"bake", "job.toml", "n"}, d, env).code, 0);  // EXR alone needs no module
  EXPECT_TRUE(fs::exists(d / "n.exr"));
}
