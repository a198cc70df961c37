// Sizes past one storage-buffer binding bake correctly in bands, and banding never changes a
// result: the same bakes with bands of 256 KiB and of the default 64 MiB are bit for bit equal.
#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "gpu_environment.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "perlin_reference.h"
#include "support/test_support.h"

namespace fs = std::filesystem;
using Flags = std::vector<std::pair<std::string, std::string>>;

namespace {

kiln::io::Image bake(kiln::Session& session, const std::string& kind, const Flags& flags) {
  return session.compute(kiln::oneshot_job(kind, flags, "unused.exr"), kind);
}

}  // namespace

// 16384 x 4096 float noise is 256 MiB, twice lavapipe's 128 MiB binding: four 64 MiB bands. Rows on
// both sides of every band boundary match the double reference as texels near the origin do.
TEST(Limits, NoiseLargerThanOneBindingBakesInBandsExactly) {
  const int w = 16384, h = 4096;
  kiln::Session& session = banded_session(64u << 20);
  const std::uint64_t binding = session.gpu().info().limits.max_storage_buffer_range;
  if (binding >= std::uint64_t(w) * h * 4 || binding < (64u << 20))
    GTEST_SKIP() << "this device binds " << binding << " bytes per storage buffer: the test needs a 256 MiB map to "
                 << "exceed one binding and 64 MiB bands to fit one (lavapipe binds 128 MiB)";
  auto img = bake(session, "noise", {{"size", kiln::concat(w, ",", h)}, {"frequency", "64,16"}, {"origin", "0,0,0.5"}});
  const int per_band = int((64u << 20) / (std::uint64_t(w) * 4));
  double worst = 0;
  for (int band = 1; band * per_band < h; ++band)
    for (int j : {band * per_band - 1, band * per_band})
      for (int i = 0; i < w; i += 7)
        worst = std::max(worst, std::fabs(img.at(i, j, 0) - ref::perlin((i + 0.5) * 64 / w, (j + 0.5) * 16 / h, 0.5)));
  EXPECT_LE(worst, 5e-7);
}

TEST(Limits, TiledResultsEqualUntiledOnesBitForBit) {
  kiln::Session& tiled = banded_session(256u << 10);
  const fs::path dir = kiln::test::fresh_dir("limits");
  // A height map and a panorama to read, written once.
  auto height = bake(test_session(), "noise", {{"size", "512"}, {"frequency", "8"}, {"octaves", "4"}});
  kiln::io::write_exr(dir / "height.exr", height, {});
  auto pano = bake(test_session(), "noise", {{"size", "512,256"}, {"frequency", "8,4"}, {"derivatives", "true"}});
  kiln::io::write_exr(dir / "pano.exr", pano, {});
  const std::vector<std::pair<std::string, Flags>> bakes = {
      {"noise", {{"size", "1024"}, {"frequency", "8"}, {"octaves", "5"}, {"derivatives", "true"}}},
      {"bump", {{"input", (dir / "height.exr").string()}, {"filter", "central4"}}},
      {"bump", {{"input", (dir / "height.exr").string()}, {"map", "normal"}, {"wrap", "clamp"}}},
      {"envmap", {{"input", (dir / "pano.exr").string()}, {"layout", "strip"}, {"size", "128"}}},
  };
  for (const auto& [kind, flags] : bakes) {
    const auto one = bake(test_session(), kind, flags), many = bake(tiled, kind, flags);
    ASSERT_EQ(one.pixels.size(), many.pixels.size()) << kind;
    std::size_t differ = 0;
    for (std::size_t k = 0; k < one.pixels.size(); ++k)
      differ += std::memcmp(&one.pixels[k], &many.pixels[k], sizeof(float)) != 0;
    EXPECT_EQ(differ, 0u) << kind << " " << flags[0].second;
  }
}
