// The flows a pipeline runs kiln in, as a new user hit them: up-to-date checks of every output
// format, a hand-written Ninja file, interrupted bakes, failed bakes and their report, the words of
// -n, plan, check and the report, options that take values, messages, recipes that do not depend
// on where kiln runs, and stale frames.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include <filesystem>
#include <limits>

#include "cli_support.h"
#include "kiln/io/display.h"
#include "kiln/io/images.h"

namespace fs = std::filesystem;
using namespace kiln::clitest;

namespace {

bool has_temporary(const fs::path& dir) {
  for (const auto& name : listing(dir))
    if (name.find("kiln-tmp") != std::string::npos) return true;
  return false;
}

}  // namespace

// Every format kiln writes carries its recipe: an entry that only exports (a PNG or a TIFF) is
// baked again when a key changes, and is up to date otherwise.
TEST(Scenes, ExportOnlyEntriesOfEveryFormatAreRebakedWhenAKeyChanges) {
  for (const char* ext : {"tif", "tiff", "png"}) {
    const fs::path d = scratch(kiln::concat("export_only_", ext));
    env_image(d, "h.exr", 16, 16);
    write(d / "job.toml",
          kiln::concat("[bake.e]\nkind = \"bump\"\ninput = \"h.exr\"\nmap = \"normal\"\nexport = \"n.", ext, "\"\n"));
    Outcome r = run_kiln({"bake", "job.toml"}, d);
    ASSERT_EQ(r.code, 0) << r.err;
    ASSERT_TRUE(fs::exists(d / kiln::concat("n.", ext)));
    r = run_kiln({"bake", "job.toml", "-n", "--set", "e.height_scale=2"}, d);
    EXPECT_EQ(r.out, "e: bake (key height_scale changed)\n") << ext;
    r = run_kiln({"bake", "job.toml", "-n"}, d);
    EXPECT_EQ(r.out, "e: up to date\n") << ext;
  }
  // The same bake a second later, in another folder: byte for byte the same TIFF (no clock in it).
  const fs::path a = scratch("tiff_a"), b = scratch("tiff_b");
  for (const fs::path& d : {a, b}) {
    env_image(d, "h.exr", 16, 16);
    write(d / "job.toml", "[bake.e]\nkind = \"bump\"\ninput = \"h.exr\"\nmap = \"normal\"\nexport = \"n.tif\"\n");
    ASSERT_EQ(run_kiln({"bake", "job.toml"}, d).code, 0);
    std::this_thread::sleep_for(std::chrono::milliseconds(1100));  // TIFF's DateTime counts seconds
  }
  EXPECT_EQ(read_file(a / "n.tif"), read_file(b / "n.tif"));
}

// Ninja compares a depfile's outputs with its build statement's as written: kiln names them
// relative to the folder it runs in, so a plain build.ninja settles after one build.
TEST(Scenes, AHandWrittenNinjaFileSettlesWithAndWithoutDepsGcc) {
  ASSERT_EQ(std::system("command -v ninja > /dev/null"), 0) << "ninja (Debian package ninja-build) is needed";
  for (const char* deps : {"", "  deps = gcc\n"}) {
    const fs::path d = scratch(*deps ? "ninja_gcc" : "ninja_plain");
    env_image(d, "h.exr", 16, 16);
    write(d / "job.toml",
          "[job]\noutput_dir = \"textures\"\n"
          "[bake.ground]\nkind = \"noise\"\nsize = 16\noutput = \"ground.exr\"\n"
          "[bake.normals]\nkind = \"bump\"\ninput = \"ground\"\nmap = \"normal\"\noutput = \"normals.exr\"\n"
          "[bake.from_file]\nkind = \"bump\"\ninput = \"h.exr\"\noutput = \"from_file.exr\"\n");
    write(d / "build.ninja", kiln::concat("rule kiln\n  command = ", quote(KILN_BINARY),
                                          " bake job.toml --depfile job.d -q\n  depfile = job.d\n", deps,
                                          "  restat = 1\n"
                                          "build textures/ground.exr textures/normals.exr textures/from_file.exr: "
                                          "kiln job.toml\n"));
    auto [code, out] = run_shell("ninja", d);
    ASSERT_EQ(code, 0) << out;
    std::tie(code, out) = run_shell("ninja -d explain", d);
    EXPECT_EQ(code, 0) << out;
    EXPECT_CONTAINS(out, "no work to do");
    EXPECT_EQ(out.find("expected depfile"), std::string::npos) << out;
    // An input the depfile names: newer, it runs the bake again.
    fs::last_write_time(d / "h.exr", fs::file_time_type::clock::now() + std::chrono::seconds(5));
    std::tie(code, out) = run_shell("ninja", d);
    EXPECT_CONTAINS(out, "bake job.toml");
  }
  // Make, which has no restat, through a stamp the depfile names as its target: touching an input
  // runs kiln once, and then nothing.
  if (std::system("command -v make > /dev/null") != 0) GTEST_SKIP() << "make is not installed";
  const fs::path d = scratch("make_stamp");
  env_image(d, "h.exr", 16, 16);
  write(d / "job.toml", "[bake.from_file]\nkind = \"bump\"\ninput = \"h.exr\"\noutput = \"d.exr\"\n");
  write(d / "Makefile", kiln::concat("textures.stamp: job.toml\n\t", quote(KILN_BINARY),
                                     " bake job.toml -q --depfile textures.d --depfile-target $@\n\ttouch $@\n"
                                     "-include textures.d\n"));
  auto [code, out] = run_shell("make", d);
  ASSERT_EQ(code, 0) << out;
  EXPECT_EQ(read_file(d / "textures.d"), "textures.stamp: job.toml h.exr\n");
  fs::last_write_time(d / "h.exr", fs::file_time_type::clock::now() + std::chrono::seconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(10));
  std::tie(code, out) = run_shell("make", d);
  EXPECT_CONTAINS(out, "bake job.toml");
  fs::last_write_time(d / "textures.stamp", fs::file_time_type::clock::now() + std::chrono::seconds(10));
  std::tie(code, out) = run_shell("make", d);
  EXPECT_CONTAINS(out, "is up to date");
}

// Ctrl-C or a kill during a bake removes the temporaries of the writes under way; and any bake,
// even one with nothing to write, removes the temporaries that killed kilns left where it writes.
TEST(Scenes, AnInterruptedBakeLeavesNoTemporaryAndLaterBakesSweepKilledOnes) {
  const fs::path d = scratch("interrupted");
  std::string job = "[job]\noutput_dir = \"out\"\n";
  for (int k = 0; k < 6; ++k)
    job +=
        kiln::concat("[bake.n", k, "]\nkind = \"noise\"\nsize = 1024\nderivatives = true\noutput = \"n", k, ".exr\"\n");
  write(d / "job.toml", job);
  for (const char* sig : {"INT", "TERM"}) {
    // Wait for a write to be under way (its temporary there), then interrupt. (A shell's background
    // job starts with SIGINT ignored, which kiln leaves so: env gives it the default back.)
    auto [code, out] =
        run_shell(kiln::concat("env --default-signal=INT ", quote(KILN_BINARY),
                               " bake job.toml -f 2> err & pid=$!; for i in $(seq 1 500); do ",
                               "grep -q wrote err && ls -a out 2>/dev/null | grep kiln-tmp > seen && break; ",
                               "sleep 0.01; done; kill -", sig, " $pid; wait $pid; echo \"exit $?\"; echo $pid > pid"),
                  d);
    EXPECT_CONTAINS(out, sig == std::string("INT") ? "exit 130" : "exit 143");
    EXPECT_FALSE(has_temporary(d / "out")) << sig;
    // What it wrote was said as it landed, and the interruption is said too.
    const std::string err = read_file(d / "err");
    EXPECT_CONTAINS(err, "kiln: wrote " + (d / "out").string());
    EXPECT_CONTAINS(err, kiln::concat("kiln: interrupted by SIG", sig));
  }
  // A temporary of a kiln that was killed (its process is gone), found by a bake with nothing to do.
  // Its name is this machine's (".n0.kiln-tmp-SPACE-PID-N.exr", SPACE as the interrupted bake wrote it).
  ASSERT_EQ(run_kiln({"bake", "job.toml", "-q"}, d).code, 0);
  const std::string dead = read_file(d / "pid").substr(0, read_file(d / "pid").find('\n'));
  const std::string seen = read_file(d / "seen");
  const std::size_t at = seen.find("kiln-tmp-");
  ASSERT_NE(at, std::string::npos) << seen;
  const std::string space = seen.substr(at + 9, 8);
  write(d / "out" / kiln::concat(".n3.kiln-tmp-", space, "-", dead, "-0.exr"), "partial");
  // Another machine's or container's temporary (a folder shared by shards): its PID means nothing
  // here, so it stays while it may be written, and goes once untouched for an hour.
  const fs::path foreign =
      d / "out" / kiln::concat(".n4.kiln-tmp-", space == "0badf00d" ? "0badf00e" : "0badf00d", "-", dead, "-0.exr");
  write(foreign, "partial");
  Outcome r = run_kiln({"bake", "job.toml"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.err, "n0: up to date");
  EXPECT_FALSE(fs::exists(d / "out" / kiln::concat(".n3.kiln-tmp-", space, "-", dead, "-0.exr")));
  EXPECT_TRUE(fs::exists(foreign));
  fs::last_write_time(foreign, fs::file_time_type::clock::now() - std::chrono::minutes(61));
  r = run_kiln({"bake", "job.toml"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(has_temporary(d / "out"));
}

// A failing bake keeps Make's rule: the entries before it are written whole and up to date (and
// said so), the failing one writes nothing, the rest are not reached; --json reports all three.
TEST(Scenes, AFailedBakeReportsWhatItWroteWhatFailedAndWhatItDidNotReach) {
  const fs::path d = scratch("failed");
  kiln::io::Image nan = filled(8, 8, 1, 0.5f);
  nan.at(3, 2, 0) = std::numeric_limits<float>::quiet_NaN();
  kiln::io::write_exr(d / "nan.exr", nan, {});
  write(d / "job.toml",
        "[bake.first]\nkind = \"noise\"\nsize = 16\noutput = \"first.exr\"\n"
        "[bake.bad]\nkind = \"bump\"\ninput = \"nan.exr\"\noutput = \"bad.exr\"\n"
        "[bake.third]\nkind = \"noise\"\nsize = 16\noutput = \"third.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml"}, d);
  EXPECT_EQ(r.code, 3);
  EXPECT_CONTAINS(r.err, "wrote " + (d / "first.exr").string());
  EXPECT_CONTAINS(r.err, "third: not baked: the bake stopped before it");
  EXPECT_CONTAINS(r.err,
                  "job.toml:5:1: error: bake.bad: " + (d / "nan.exr").string() + ": texel (3, 2) of channel Y is NaN");
  EXPECT_TRUE(fs::exists(d / "first.exr"));
  EXPECT_FALSE(fs::exists(d / "bad.exr"));
  EXPECT_FALSE(fs::exists(d / "third.exr"));
  r = run_kiln({"bake", "job.toml", "-n"}, d);
  EXPECT_CONTAINS(r.out, "first: up to date\n");
  r = run_kiln({"bake", "job.toml", "--json", "-f"}, d);
  EXPECT_EQ(r.code, 3);
  EXPECT_CONTAINS(r.out, "\"name\": \"first\", \"kind\": \"noise\", \"status\": \"baked\"");
  EXPECT_CONTAINS(r.out, "{\"path\": \"" + (d / "first.exr").string() + "\"");
  EXPECT_CONTAINS(r.out, "\"name\": \"bad\", \"kind\": \"bump\", \"status\": \"failed\"");
  EXPECT_CONTAINS(r.out, "of channel Y is NaN; a height map must be finite\", \"exit_code\": 3");
  EXPECT_CONTAINS(r.out, "\"name\": \"third\", \"kind\": \"noise\", \"status\": \"not reached\"");
  EXPECT_CONTAINS(r.out, "\"failed\": \"bad\",\n  \"error\": \"job.toml:5:1: error: bake.bad: ");  // at the top too
  EXPECT_CONTAINS(r.out, "a height map must be finite\",\n  \"exit_code\": 3\n}");

  // What can be seen before baking (an input that is no image) stops the bake before it writes
  // anything, and `kiln check` and `-n` find it too, at the entry.
  write(d / "garbage.png", "garbage");
  write(d / "early.toml",
        "[bake.first]\nkind = \"noise\"\nsize = 16\noutput = \"e_first.exr\"\n"
        "[bake.bad]\nkind = \"bump\"\ninput = \"garbage.png\"\noutput = \"e_bad.exr\"\n");
  for (std::vector<std::string> args :
       {std::vector<std::string>{"check", "early.toml"}, {"bake", "early.toml", "-n"}, {"bake", "early.toml"}}) {
    r = run_kiln(args, d);
    EXPECT_EQ(r.code, 2) << args[0];
    EXPECT_CONTAINS(r.err, "early.toml:5:1: error: bake.bad: cannot read " + (d / "garbage.png").string());
  }
  EXPECT_FALSE(fs::exists(d / "e_first.exr"));

  // A write that fails (a full disk): the entry computed after it wrote nothing and says so.
  write(d / "disk.toml",
        "[job]\noutput_dir = \"disk\"\n"
        "[bake.big]\nkind = \"noise\"\nsize = 1024\noutput = \"big.exr\"\n"
        "[bake.small]\nkind = \"noise\"\nsize = 16\noutput = \"small.exr\"\n");
  r = run_kiln({"bake", "disk.toml", "--json"}, d, "ulimit -f 200;");
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_CONTAINS(r.out, "\"name\": \"big\", \"kind\": \"noise\", \"status\": \"failed\"");
  EXPECT_CONTAINS(r.out, "\"name\": \"small\", \"kind\": \"noise\", \"status\": \"not reached\"");
  EXPECT_FALSE(fs::exists(d / "disk" / "small.exr"));
}

// One planner, one vocabulary: -n, plan, check and the bake's report say the same of each entry.
TEST(Scenes, DryRunsPlansChecksAndBakesUseOneVocabulary) {
  const fs::path d = scratch("vocabulary");
  write(d / "job.toml",
        "[bake.hidden_height]\nkind = \"noise\"\nsize = 16\n"
        "[bake.chain_normals]\nkind = \"bump\"\ninput = \"hidden_height\"\nmap = \"normal\"\noutput = \"c.exr\"\n"
        "[bake.ground]\nkind = \"noise\"\nsize = 16\noutput = \"ground.exr\"\n"
        "[bake.ground_normals]\nkind = \"bump\"\ninput = \"ground\"\noutput = \"g.exr\"\n");
  const std::string fused = "fused (bake.chain_normals evaluates it in its own pass)";
  Outcome r = run_kiln({"bake", "job.toml", "-n"}, d);
  EXPECT_CONTAINS(r.out, "hidden_height: " + fused + "\n");
  EXPECT_CONTAINS(r.out, "chain_normals: bake (missing ");
  r = run_kiln({"plan", "job.toml"}, d);
  EXPECT_CONTAINS(r.out, "hidden_height (noise): " + fused + "\n");
  r = run_kiln({"check", "job.toml"}, d);
  EXPECT_CONTAINS(r.out, "would bake: chain_normals (missing ");
  EXPECT_CONTAINS(r.out, "; fused: 1");
  r = run_kiln({"bake", "job.toml", "--json"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out,
                  "\"name\": \"hidden_height\", \"kind\": \"noise\", \"status\": \"skipped\", \"action\": "
                  "\"fused\", \"reason\": \"bake.chain_normals evaluates it in its own pass\"");
  // Everything up to date: each says so, with a reason, and --json names the outputs that are there.
  r = run_kiln({"bake", "job.toml", "-n"}, d);
  EXPECT_EQ(r.out,
            "hidden_height: not needed (the entries that use it are not baked)\nchain_normals: up to date\n"
            "ground: up to date\nground_normals: up to date\n");
  r = run_kiln({"bake", "job.toml", "ground_normals", "-n"}, d);
  EXPECT_CONTAINS(r.out, "ground: not needed (the entries that use it are not baked)\n");
  r = run_kiln({"check", "job.toml"}, d);
  EXPECT_CONTAINS(r.out, "ok, 4 entries; would bake: nothing; up to date: 3; not needed: 1\n");
  r = run_kiln({"bake", "job.toml", "--json"}, d);
  EXPECT_CONTAINS(r.out,
                  "\"name\": \"ground\", \"kind\": \"noise\", \"status\": \"skipped\", \"action\": \"up to "
                  "date\", \"reason\": \"its outputs carry the recipe a bake would write\", \"outputs\": "
                  "[{\"path\": \"" +
                      (d / "ground.exr").string() + "\"");
  // A target without an output is baked, and says that nothing was written.
  r = run_kiln({"bake", "job.toml", "hidden_height"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.err, "hidden_height: baked; a target without output or export: nothing is written");
  // A missing input: check, plan and bake all point at the key, with exit 2.
  write(d / "missing.toml", "[bake.a]\nkind = \"bump\"\ninput = \"nowhere.png\"\noutput = \"a.exr\"\n");
  for (const char* command : {"check", "plan", "bake"}) {
    r = run_kiln({command, "missing.toml"}, d);
    EXPECT_EQ(r.code, 2) << command;
    EXPECT_CONTAINS(r.err, "missing.toml:3:9: error: bake.a.input: no such file");
  }
}

// --set takes one assignment (the target after it stays a target); a boolean flag takes no
// separate value (the INPUT after it stays the input).
TEST(Scenes, OptionsTakeTheirValueAndNothingAfterIt) {
  const fs::path d = scratch("options");
  env_image(d, "height.exr", 16, 16);
  write(d / "job.toml",
        "[bake.ground]\nkind = \"noise\"\nsize = 16\noutput = \"ground.exr\"\n"
        "[bake.other]\nkind = \"noise\"\nsize = 16\noutput = \"other.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml", "--set", "ground.octaves=2", "ground"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(d / "ground.exr"));
  EXPECT_FALSE(fs::exists(d / "other.exr"));  // only the target
  r = run_kiln({"bump", "--fold", "height.exr", "--map", "normal", "-o", "f.exr"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(kiln::io::image_info(d / "f.exr").channels, (std::vector<std::string>{"R", "G", "B", "fold"}));
  r = run_kiln({"bump", "--fold=false", "height.exr", "--map", "normal", "-o", "g.exr"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(kiln::io::image_info(d / "g.exr").channels, (std::vector<std::string>{"R", "G", "B"}));
  r = run_kiln({"bump", "--no-fold", "height.exr", "-o", "h.exr"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  r = run_kiln({"bump", "--fold=maybe", "height.exr", "-o", "i.exr"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "kiln: error: --fold maybe: must be true or false (got 'maybe')");
  // --set cannot change an entry's kind; --preview-size alone asks for previews.
  r = run_kiln({"bake", "job.toml", "--set", "ground.kind=rd"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "--set ground.kind=rd: an entry's kind is fixed by its job file");
  r = run_kiln({"bake", "job.toml", "--preview-size", "32"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(fs::exists(d / "ground.thumb.png"));
  // Two inputs, one positional and one --input, are refused rather than one ignored.
  r = run_kiln({"bump", "height.exr", "--input", "other.exr", "-o", "j.exr"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "--input excludes INPUT");
  // A colour of two components is a slip: one value (for all) or three.
  r = run_kiln({"preview", "height.exr", "--tint", "0.8,0.5", "-o", "k.exr"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "--tint 0.8,0.5: takes 1 number (for all) or 3 numbers (got 2)");
}

// Messages: a job file's error leads with its position; an unknown command names the nearest; a
// truncated PNG says so in one line; the device named in the environment is named as such.
TEST(Scenes, MessagesSayWhatWasWrongWhereTheUserWroteIt) {
  const fs::path d = scratch("messages");
  write(d / "job.toml", "[bake.a]\nkind = \"noise\"\noctave = 4\noutput = \"a.exr\"\n");
  Outcome r = run_kiln({"check", "job.toml"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(
      r.err.rfind("job.toml:3:1: error: unknown key 'octave' in bake.a (kind noise) (did you mean 'octaves'?)", 0), 0u)
      << r.err;
  r = run_kiln({"nosie", "--size", "8", "-o", "a.exr"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "kiln: error: unknown command 'nosie' (did you mean 'noise'?)");
  r = run_kiln({"version"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "(did you mean '--version'?)");
  // A PNG cut short: one line of kiln's, none of libpng's.
  kiln::io::Image img = filled(64, 64, 3, 0.5f);
  kiln::io::write_integer_image(d / "whole.png", img, 8);
  write(d / "cut.png", read_file(d / "whole.png").substr(0, 120));
  r = run_kiln({"bump", "cut.png", "-o", "b.exr"}, d);
  EXPECT_EQ(r.code, 2);
  EXPECT_EQ(count_of(r.err, "\n"), 1u) << r.err;
  EXPECT_EQ(r.err.rfind("kiln: error: cannot read " + (d / "cut.png").string() + ": ", 0), 0u) << r.err;
  r = run_kiln({"noise", "--size", "8", "-o", "n.exr"}, d, "KILN_DEVICE=nvidia");
  EXPECT_EQ(r.code, 4);
  EXPECT_CONTAINS(r.err, "kiln: error: KILN_DEVICE=nvidia: no such device");
  // --json answers on stdout even when nothing could be baked.
  r = run_kiln({"bake", "job.toml", "--json"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.out, "\"error\": \"job.toml:3:1: error: unknown key 'octave'");
  EXPECT_CONTAINS(r.out, "\"exit_code\": 1");
  r = run_kiln({"bake", ".", "--json"}, d);
  EXPECT_EQ(r.code, 2);
  EXPECT_CONTAINS(r.out, "cannot read job file .: it is a folder, not a TOML file");
  // Command-line slips say what to write instead.
  r = run_kiln({"noise", "--size", "8", "-o=n.exr"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, "-o=n.exr: a short option takes its value after a space");
  r = run_kiln({"noise", "--fractal", "fbm", "--fractal", "ridged", "-o", "n.exr"}, d);
  EXPECT_CONTAINS(r.err, "--fractal is given more than once");
  r = run_kiln({"noise", "--tileable", "false", "-o", "n.exr"}, d);
  EXPECT_CONTAINS(r.err, "--tileable takes no separate value; write --tileable, --no-tileable or --tileable=false");
  // The [job] table's keys can be set too; an input that is another entry's output names the entry.
  write(d / "two.toml",
        "[bake.h]\nkind = \"noise\"\nsize = 8\noutput = \"h.exr\"\n"
        "[bake.n]\nkind = \"bump\"\ninput = \"h.exr\"\noutput = \"n.exr\"\n");
  const std::string named =
      "two.toml:7:9: error: bake.n.input names " + (d / "h.exr").string() +
      ", which bake.h writes: write input = \"h\" to use that entry (baked first, and rebaked with it)";
  r = run_kiln({"check", "two.toml"}, d);
  EXPECT_EQ(r.code, 1);
  EXPECT_CONTAINS(r.err, named);
  r = run_kiln({"bake", "two.toml", "h", "--set", "job.format=half", "--json"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(kiln::io::image_info(d / "h.exr").channels.size(), 1u);
  EXPECT_EQ(kiln::io::read_image(d / "h.exr").stored_as, "half");
  // Once the file is there, too: read as a file, it would be read before h is rebaked, and stay
  // stale after it (a bake of the whole job would say it was up to date).
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"check", "two.toml"}, std::vector<std::string>{"bake", "two.toml", "-n"},
        std::vector<std::string>{"bake", "two.toml"}}) {
    r = run_kiln(args, d);
    EXPECT_EQ(r.code, 1) << args[0];
    EXPECT_CONTAINS(r.err, named);
  }
  EXPECT_FALSE(fs::exists(d / "n.exr"));
}

// The same output from the same input is up to date however the paths were typed, from whichever
// folder.
TEST(Scenes, OneShotRecipesDoNotDependOnTheWorkingDirectory) {
  const fs::path d = scratch("cwd");
  env_image(d, "height.exr", 16, 16);
  fs::create_directories(d / "sub");
  Outcome r = run_kiln({"bump", "height.exr", "-o", "d.exr"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  r = run_kiln({"bump", "../height.exr", "-o", "../d.exr"}, d / "sub");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.err, "bump: up to date");
}

// A sequence whose frames change (another `every`) removes the frames it no longer makes, which
// would otherwise look current; a dry run says it would.
TEST(Scenes, StaleFramesAreRemovedAndADryRunListsThem) {
  const fs::path d = scratch("frames");
  write(d / "job.toml",
        "[bake.r]\nkind = \"rd\"\nsize = 16\nsteps = 4\nevery = 2\nexport = \"rd/v_{frame}.png\"\n"
        "output = \"rd/f_{frame}.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml", "-q"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(listing(d / "rd"), (std::vector<std::string>{"f_0000.exr", "f_0002.exr", "f_0004.exr", "v_0000.png",
                                                         "v_0002.png", "v_0004.png"}));
  r = run_kiln({"bake", "job.toml", "-n", "--set", "r.every=4"}, d);
  EXPECT_CONTAINS(r.out, "  would remove " + (d / "rd/f_0002.exr").string() + " (no longer made)\n");
  EXPECT_CONTAINS(r.out, "  would remove " + (d / "rd/v_0002.png").string() + " (no longer made)\n");
  EXPECT_EQ(listing(d / "rd").size(), 6u);                      // a dry run removes nothing
  r = run_kiln({"plan", "job.toml", "--set", "r.every=4"}, d);  // the same planner says the same
  EXPECT_CONTAINS(r.out, "  would remove " + (d / "rd/f_0002.exr").string() + " (no longer made)\n");
  r = run_kiln({"plan", "job.toml", "--set", "r.every=4", "--json"}, d);
  EXPECT_CONTAINS(r.out, "\"would_remove\": [\"" + (d / "rd/f_0002.exr").string() + "\"");
  r = run_kiln({"check", "job.toml", "--set", "r.every=4"}, d);
  EXPECT_CONTAINS(r.out, "; would remove 2 files no longer made");
  r = run_kiln({"bake", "job.toml", "--preview", "-q"}, d);  // thumbnails beside the frames
  ASSERT_TRUE(fs::exists(d / "rd/f_0002.thumb.png"));
  // A copy the user keeps under a frame's name carries the recipe, but kiln did not write it there
  // (no record in the folder's .kiln_log): it is the user's, and stays.
  fs::copy_file(d / "rd/f_0002.exr", d / "rd/f_0001.exr");
  r = run_kiln({"bake", "job.toml", "--set", "r.every=4", "--preview"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.err, "removed " + (d / "rd/f_0002.exr").string() + " (bake.r no longer makes it)");
  EXPECT_CONTAINS(r.err, "removed " + (d / "rd/f_0002.thumb.png").string() + " (bake.r no longer makes it)");
  EXPECT_EQ(r.err.find("f_0001.exr"), std::string::npos) << r.err;
  EXPECT_EQ(listing(d / "rd"), (std::vector<std::string>{"f_0000.exr", "f_0000.thumb.png", "f_0001.exr", "f_0004.exr",
                                                         "f_0004.thumb.png", "v_0000.png", "v_0004.png"}));
}

// Thumbnails show radiance as radiance: a panorama with tiny negative values is not turned into
// false colour (which is for data signed by nature).
TEST(Scenes, ThumbnailsOfRadianceWithTinyNegativesAreNotFalseColour) {
  const fs::path d = scratch("thumbs");
  kiln::io::Image pano = filled(64, 32, 3, 0.18f);
  pano.at(5, 5, 1) = -0.003f;
  kiln::io::write_exr(d / "pano.exr", pano, {});
  write(d / "job.toml", "[bake.e]\nkind = \"envmap\"\ninput = \"pano.exr\"\nto = \"latlong\"\noutput = \"e.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml", "--preview", "-q"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  const kiln::io::Image thumb = kiln::io::read_image(d / "e.thumb.png");
  // sRGB of 0.18 is 0.461; false colour would show 0.18 / max as 1.0 (white).
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(thumb.at(40, 20, c), 0.461f, 2.0f / 255) << c;
}
