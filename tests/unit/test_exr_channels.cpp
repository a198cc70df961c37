// EXR inputs are read through OpenEXR, in the channel order OpenImageIO 2.4 presents (kiln read
// them through OpenImageIO before, so "the first channel" must keep its meaning). The expected
// orders are what `oiiotool --info -v` (OpenImageIO 2.4.7) printed for files with these channels.
#include <ImfRgbaFile.h>
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "kiln/io/text_attributes.h"
#include "support/test_support.h"

namespace {

std::vector<std::string> names(const std::string& list) { return kiln::split(list, ','); }

}  // namespace

TEST(ExrChannels, AreInOpenImageIOsOrder) {
  const auto dir = kiln::test::fresh_dir("exr_channels");
  const std::vector<std::pair<std::string, std::string>> cases = {{"R,X,Y,Depth,B,G", "R,G,B,X,Y,Depth"},
                                                                  {"Z,Y,X", "X,Y,Z"},
                                                                  {"A,Y,Z", "Y,A,Z"},
                                                                  {"Y,A,R", "R,Y,A"},
                                                                  {"Z,A,B,G,R", "R,G,B,A,Z"},
                                                                  {"Y,Z", "Y,Z"},
                                                                  {"X,Z,A", "X,Z,A"},
                                                                  {"N.X,N.Y,N.real,N.Q", "N.X,N.Y,N.real,N.Q"}};
  for (const auto& [written, presented] : cases) {
    kiln::io::Image image;
    image.width = image.height = 2;
    image.channels = names(written);
    // Each channel holds its position in the written list, so the read says which is which.
    for (int p = 0; p < 4; ++p)
      for (std::size_t c = 0; c < image.channels.size(); ++c) image.pixels.push_back(float(c));
    kiln::io::write_exr(dir / "t.exr", image, {});
    const kiln::io::Image read = kiln::io::read_exr(dir / "t.exr");
    EXPECT_EQ(read.channels, names(presented)) << written;
    EXPECT_EQ(kiln::io::exr_info(dir / "t.exr").channels, names(presented)) << written;
    for (std::size_t c = 0; c < read.channels.size(); ++c) {
      const auto at = std::find(image.channels.begin(), image.channels.end(), read.channels[c]);
      EXPECT_EQ(read.pixels[c], float(at - image.channels.begin())) << written << " " << read.channels[c];
    }
  }
}

// Luminance-chroma files (Y, RY, BY, chroma subsampled 2x2) are read as R, G, B (and A), as
// OpenImageIO reads them. A flat colour survives the conversion within 1 % of its luminance
// (about 0.49 here): chroma is stored in half relative to it (measured 0.0013 on blue).
TEST(ExrChannels, LuminanceChromaFilesReadAsRgb) {
  const auto dir = kiln::test::fresh_dir("exr_yc");
  const int w = 8, h = 6;
  std::vector<Imf::Rgba> pixels(std::size_t(w) * h, Imf::Rgba(0.8f, 0.4f, 0.1f, 0.5f));
  {
    Imf::RgbaOutputFile out((dir / "yc.exr").c_str(), w, h, Imf::WRITE_YCA);
    out.setFrameBuffer(pixels.data(), 1, w);
    out.writePixels(h);
  }
  const kiln::io::Image read = kiln::io::read_exr(dir / "yc.exr");
  ASSERT_EQ(read.channels, names("R,G,B,A"));
  EXPECT_EQ(kiln::io::exr_info(dir / "yc.exr").channels, names("R,G,B,A"));
  ASSERT_EQ(read.pixels.size(), std::size_t(w) * h * 4);
  for (int k = 0; k < w * h; ++k) {
    EXPECT_NEAR(read.pixels[4 * k], 0.8, 0.005);
    EXPECT_NEAR(read.pixels[4 * k + 1], 0.4, 0.005);
    EXPECT_NEAR(read.pixels[4 * k + 2], 0.1, 0.005);
    EXPECT_NEAR(read.pixels[4 * k + 3], 0.5, 0.005);
  }
}

// The recipes a TIFF export carries are read from its ImageDescription without an image library:
// they round-trip, and a damaged or hostile length (past the text, or one that wraps a 64-bit sum)
// ends the list instead of reading out of bounds or looping.
TEST(TextAttributes, RoundTripAndSurviveHostileLengths) {
  const kiln::io::Attributes attrs = {{"kiln:recipe", "[bake.a]\nkind = \"noise\"\n"}, {"kiln:recipeHash", "ab"}};
  EXPECT_EQ(kiln::io::unpacked_attributes(kiln::io::packed_attributes(attrs)), attrs);
  const std::string head = "kiln attributes\n";
  EXPECT_TRUE(kiln::io::unpacked_attributes(head + "k 18446744073709551592\nvalue\n").empty());  // wraps
  EXPECT_TRUE(kiln::io::unpacked_attributes(head + "k 99999999999999999999999\nv\n").empty());   // out of range
  EXPECT_TRUE(kiln::io::unpacked_attributes(head + "k 10\nshort\n").empty());                    // past the end
  EXPECT_TRUE(kiln::io::unpacked_attributes(head + "k 5x\nvalue\n").empty());                    // not a number
  EXPECT_EQ(kiln::io::unpacked_attributes(head + "a 1\nx\nb 99\ny\n"), (kiln::io::Attributes{{"a", "x"}}));
}
