// A bake's plan states the device memory it holds: the budget check, made from the plans before
// anything runs, is the memory the bakes then allocate (to the rounding of one in-place import).
#include <gtest/gtest.h>

#include "gpu_environment.h"
#include "kiln/bakers/baker.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using Flags = std::vector<std::pair<std::string, std::string>>;

namespace {

fs::path image_file(const std::string& name, int w, int h, int channels, float value) {
  kiln::io::Image img;
  img.width = w;
  img.height = h;
  for (int c = 0; c < channels; ++c) img.channels.push_back(std::string(1, "RGBA"[c]));
  img.pixels.assign(std::size_t(w) * h * channels, value);
  for (std::size_t k = 0; k < img.pixels.size(); ++k) img.pixels[k] += 1e-3f * float(k % 97);  // not flat
  const fs::path p = kiln::test::scratch_dir() / (name + ".exr");
  kiln::io::write_exr(p, img, {});
  return p;
}

struct Measured {
  std::uint64_t planned = 0, held = 0;
};

// Plans the job's entry `name` as a bake does, bakes it, and measures what it held on the device.
Measured measure(kiln::Session& session, const kiln::job::Job& job, const std::string& name) {
  kiln::gpu::Context& ctx = session.gpu();
  const kiln::job::Entry& entry = *job.find(name);
  const kiln::bakers::Baker* baker = kiln::bakers::find_baker(entry.kind);
  kiln::bakers::PlanInputs in{&job, ctx.profile(), {}, {}, session.log()};
  for (const auto& input : entry.inputs)
    if (baker->fuses && baker->fuses(entry, *job.find(input))) in.fused[input] = job.find(input);
  const kiln::bakers::BakePlan plan = baker->prepare(entry, in);
  const std::uint64_t before = ctx.memory_in_use();
  ctx.reset_peak();
  session.compute(job, name);
  return {plan.device_bytes(), ctx.peak_memory() - before};
}

void expect_truthful(kiln::Session& session, const kiln::job::Job& job, const std::string& name,
                     const std::string& what) {
  const Measured m = measure(session, job, name);
  const std::uint64_t slack = session.gpu().host_import_alignment();  // an import rounds its size up
  EXPECT_GT(m.planned, 0u) << what;
  EXPECT_GE(m.held, m.planned) << what;
  EXPECT_LE(m.held, m.planned + slack) << what;
}

void expect_truthful(kiln::Session& session, const std::string& kind, const Flags& flags) {
  std::string what = kind;
  for (const auto& [k, v] : flags) what += kiln::concat(" --", k, " ", v);
  expect_truthful(session, kiln::oneshot_job(kind, flags, "unused.exr"), kind, what);
}

}  // namespace

TEST(Plans, NoiseHoldsWhatItsPlanStates) {
  expect_truthful(test_session(), "noise", {{"size", "1024"}, {"octaves", "8"}, {"derivatives", "true"}});
  expect_truthful(banded_session(1u << 20), "noise", {{"size", "1000,700"}, {"derivatives", "true"}});  // bands
}

TEST(Plans, BumpHoldsWhatItsPlanStates) {
  const std::string height = image_file("height", 512, 384, 1, 0.5f).string();
  expect_truthful(test_session(), "bump", {{"input", height}});
  expect_truthful(test_session(), "bump", {{"input", height}, {"map", "normal"}, {"fold", "true"}, {"angle", "true"}});
  expect_truthful(banded_session(256u << 10), "bump", {{"input", height}, {"map", "position"}, {"surface", "torus"}});
  const std::string square = image_file("square", 256, 256, 1, 0.5f).string();
  expect_truthful(test_session(), "bump", {{"input", square}, {"filter", "spectral"}, {"map", "normal"}});
  // A noise entry fused into the bump map: its own pass, then the surface pass.
  const kiln::job::Job fused = kiln::job::parse_job_text(
      "[bake.n]\nkind = \"noise\"\nsize = 512\noctaves = 3\n"
      "[bake.b]\nkind = \"bump\"\ninput = \"n\"\nmap = \"object_normal\"\nsurface = \"sphere\"\noutput = \"b.exr\"\n",
      kiln::test::scratch_dir() / "fused.toml", kiln::bakers::all_schemas(), {});
  expect_truthful(test_session(), fused, "b", "bump of fused noise");
}

TEST(Plans, EnvmapHoldsWhatItsPlanStates) {
  // 4 channels of 1024 x 512 floats: 8 MiB, imported in place where the device can.
  const std::string rgba = image_file("pano_rgba", 1024, 512, 4, 1.0f).string();
  expect_truthful(test_session(), "envmap", {{"input", rgba}, {"size", "128"}});
  const std::string rgb = image_file("pano_rgb", 256, 128, 3, 1.0f).string();
  expect_truthful(test_session(), "envmap", {{"input", rgb}, {"to", "sphere"}, {"samples", "4"}});
}

TEST(Plans, ReactionDiffusionHoldsWhatItsPlanStates) {
  const std::string feed = image_file("feed", 64, 64, 1, 0.03f).string();
  const std::string tensor = image_file("tensor", 64, 64, 2, 1.0f).string();
  expect_truthful(test_session(), "rd", {{"size", "64"}, {"steps", "4"}});
  expect_truthful(test_session(), "rd", {{"size", "64"}, {"steps", "4"}, {"feed_map", feed}, {"kill_map", feed}});
  expect_truthful(test_session(), "rd",
                  {{"size", "64"}, {"steps", "2"}, {"model", "linear"}, {"dt", "0.1"}, {"anisotropy_map", tensor}});
  expect_truthful(test_session(), "rd", {{"size", "64"}, {"steps", "4"}, {"solver", "gaussian"}, {"dt", "4"}});
  expect_truthful(test_session(), "rd", {{"size", "64"}, {"steps", "4"}, {"model", "turing"}});
}

TEST(Plans, PreviewHoldsWhatItsPlanStates) {
  const std::string pano = image_file("preview_pano", 256, 128, 3, 1.0f).string();
  const std::string deriv = image_file("deriv", 64, 64, 2, 0.0f).string();
  const std::string height = image_file("preview_height", 64, 64, 1, 0.0f).string();
  expect_truthful(test_session(), "preview", {{"input", pano}, {"size", "64"}, {"material", "diffuse"}});
  expect_truthful(test_session(), "preview",
                  {{"input", pano}, {"size", "48"}, {"object", "teapot"}, {"material", "glass"}, {"samples", "1"}});
  expect_truthful(test_session(), "preview",
                  {{"input", pano}, {"size", "32"}, {"bump", deriv}, {"height", height}, {"bump_method", "both"}});
}

TEST(Plans, IblHoldsWhatItsPlanStates) {
  const std::string pano = image_file("ibl_pano", 256, 128, 3, 1.0f).string();
  auto job = [&](const Flags& flags, const std::string& output) { return kiln::oneshot_job("ibl", flags, output); };
  expect_truthful(test_session(), job({{"input", pano}, {"size", "16"}}, "unused_{mip}.exr"), "ibl", "ibl specular");
  expect_truthful(test_session(), job({{"input", pano}, {"map", "irradiance"}, {"size", "8"}}, "unused.exr"), "ibl",
                  "ibl irradiance");
  const std::string cross = image_file("ibl_cross", 64, 48, 3, 1.0f).string();  // SH of a cube: read as GL faces
  expect_truthful(test_session(), job({{"input", cross}, {"map", "sh"}}, "unused.json"), "ibl", "ibl sh of a cube");
  expect_truthful(test_session(), job({{"map", "brdf"}, {"size", "16"}}, "unused.exr"), "ibl", "ibl brdf");
  // A lat-long's SH are summed over its own texels on the host: the plan states no device memory,
  // and the bake holds none.
  for (const std::string map : {"sh", "irradiance"}) {
    Flags flags = {{"input", pano}, {"map", map}};
    if (map == "irradiance") flags.push_back({"method", "sh"});
    const Measured m = measure(test_session(), job(flags, map == "sh" ? "unused.json" : "unused.exr"), "ibl");
    EXPECT_EQ(m.held, m.planned) << map;
    if (map == "sh") {
      EXPECT_EQ(m.planned, 0u);
    }
  }
}
