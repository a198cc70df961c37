// The OpenEXR project's own test images (openexr-images, in ../shared/data/openexr-images beside
// the source tree; KILN_OPENEXR_IMAGES names another copy, such as the whole corpus): every valid
// image is read by kiln as OpenEXR's own interfaces read the part, view and channels kiln reads
// by default (docs/CONVENTIONS.md, "Input channels"), bit for bit; every damaged file is refused
// with a kiln::Error (exit 2 or 3) that names it. tests/cli/test_openexr_images.cpp runs the
// kiln binary over the damaged files, for its time and memory.
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputPart.h>
#include <ImfMultiPartInputFile.h>
#include <ImfMultiView.h>
#include <ImfPartType.h>
#include <ImfRgbaFile.h>
#include <ImfStandardAttributes.h>
#include <gtest/gtest.h>
#include <half.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "kiln/core/error.h"
#include "kiln/core/text.h"
#include "kiln/io/images.h"

namespace {

namespace fs = std::filesystem;

fs::path corpus() {
  if (const char* dir = std::getenv("KILN_OPENEXR_IMAGES"); dir && *dir) return dir;
  return fs::path(KILN_SOURCE_DIR) / ".." / "shared" / "data" / "openexr-images";
}

std::vector<fs::path> files_under(const fs::path& root, bool damaged) {
  std::vector<fs::path> out;
  for (const auto& e : fs::recursive_directory_iterator(root)) {
    if (!e.is_regular_file()) continue;
    const bool in_damaged = fs::relative(e.path(), root).begin()->string() == "Damaged";
    if (damaged && in_damaged && e.path().extension() != ".rst") out.push_back(e.path());
    if (!damaged && !in_damaged && e.path().extension() == ".exr") out.push_back(e.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// An image as the reference reads it: each channel's plane, by the name kiln gives it.
using Planes = std::map<std::string, std::vector<float>>;

struct Reference {
  bool deep = false;
  int width = 0, height = 0;
  Planes planes;
};

// A value as stored, to float: half by Imath's table (the conversion OpenEXR's own frame buffers
// make), uint by value.
float stored_value(Imf::PixelType type, const char* at) {
  if (type == Imf::HALF) {
    Imath::half h;
    std::memcpy(&h, at, sizeof h);
    return float(h);
  }
  if (type == Imf::UINT) {
    unsigned v;
    std::memcpy(&v, at, sizeof v);
    return float(v);
  }
  float f;
  std::memcpy(&f, at, sizeof f);
  return f;
}

// The part, view and channels kiln reads by default, written from docs/CONVENTIONS.md with
// OpenEXR's interfaces: part 0; of a multi-view part its default view (OpenEXR's defaultViewName,
// channelsInView, channelsInNoView, removeViewName); of that, R, G, B and A where there are R, G
// and B, else every unlayered channel; luminance and chroma through RgbaInputFile. Each channel
// is read in its own pixel type and converted here.
Reference reference(const fs::path& path, const kiln::io::ImageSelection& chosen) {
  Reference ref;
  Imf::MultiPartInputFile file(path.c_str());
  const int part_index = chosen.part_index.value_or(0);
  const Imf::Header& header = file.header(part_index);
  if (header.hasType() && Imf::isDeepData(header.type())) {
    ref.deep = true;
    return ref;
  }
  const Imath::Box2i dw = header.dataWindow();
  ref.width = dw.max.x - dw.min.x + 1;
  ref.height = dw.max.y - dw.min.y + 1;
  const std::size_t texels = std::size_t(ref.width) * ref.height;
  // name in the view -> name in the file
  std::map<std::string, std::string> names;
  if (Imf::hasMultiView(header)) {
    const Imf::StringVector& views = Imf::multiView(header);
    const std::string view = chosen.view.empty() ? Imf::defaultViewName(views) : chosen.view;
    const Imf::ChannelList in_view = Imf::channelsInView(view, header.channels(), views);
    for (auto c = in_view.begin(); c != in_view.end(); ++c) names[Imf::removeViewName(c.name(), view)] = c.name();
    const Imf::ChannelList shared = Imf::channelsInNoView(header.channels(), views);
    for (auto c = shared.begin(); c != shared.end(); ++c) names.emplace(c.name(), c.name());
  } else {
    for (auto c = header.channels().begin(); c != header.channels().end(); ++c) names[c.name()] = c.name();
  }
  const std::string dot = chosen.layer.empty() ? "" : chosen.layer + ".";
  std::vector<std::string> wanted;
  if (!chosen.channels.empty()) {
    for (const auto& c : chosen.channels) wanted.push_back(dot + c);
  } else if (names.count(dot + "Y") && names.count(dot + "RY") && names.count(dot + "BY")) {
    // Luminance and chroma: OpenEXR's RGBA interface converts them.
    const std::string prefix = names.at(dot + "Y").substr(0, names.at(dot + "Y").size() - 1);
    Imf::RgbaInputFile rgba(path.c_str(), prefix.empty() ? "" : prefix.substr(0, prefix.size() - 1));
    std::vector<Imf::Rgba> pixels(texels);
    rgba.setFrameBuffer(pixels.data() - dw.min.x - std::ptrdiff_t(dw.min.y) * ref.width, 1, ref.width);
    rgba.readPixels(dw.min.y, dw.max.y);
    for (const char* c : {"R", "G", "B", "A"}) {
      if (*c == 'A' && !(rgba.channels() & Imf::WRITE_A)) continue;
      std::vector<float>& plane = ref.planes[dot + c];
      for (const auto& p : pixels) plane.push_back(float(*c == 'R' ? p.r : *c == 'G' ? p.g : *c == 'B' ? p.b : p.a));
    }
    return ref;
  } else {
    for (const auto& [name, stored] : names)
      if (name.rfind(dot, 0) == 0 && name.find('.', dot.size()) == std::string::npos) wanted.push_back(name);
    auto has = [&](const char* c) { return std::find(wanted.begin(), wanted.end(), dot + c) != wanted.end(); };
    if (has("R") && has("G") && has("B")) {
      std::vector<std::string> colour = {dot + "R", dot + "G", dot + "B"};
      if (has("A")) colour.push_back(dot + "A");
      wanted = colour;
    }
  }
  Imf::InputPart part(file, part_index);
  Imf::FrameBuffer fb;
  std::vector<std::vector<char>> stored(wanted.size());
  for (std::size_t k = 0; k < wanted.size(); ++k) {
    const Imf::Channel& ch = *header.channels().findChannel(names.at(wanted[k]));
    const std::size_t size = ch.type == Imf::HALF ? 2 : 4;
    stored[k].resize(texels * size);
    char* origin = stored[k].data() - (std::ptrdiff_t(dw.min.x) + std::ptrdiff_t(dw.min.y) * ref.width) * size;
    fb.insert(names.at(wanted[k]), Imf::Slice(ch.type, origin, size, size * ref.width));
  }
  part.setFrameBuffer(fb);
  part.readPixels(dw.min.y, dw.max.y);
  for (std::size_t k = 0; k < wanted.size(); ++k) {
    const Imf::Channel& ch = *header.channels().findChannel(names.at(wanted[k]));
    const std::size_t size = ch.type == Imf::HALF ? 2 : 4;
    std::vector<float>& plane = ref.planes[wanted[k]];
    for (std::size_t t = 0; t < texels; ++t) plane.push_back(stored_value(ch.type, stored[k].data() + t * size));
  }
  return ref;
}

// Kiln's read of `path` under `selection`, held to the reference: the same size, the same
// channels, each bit for bit (NaN payloads and all).
void expect_read_as_openexr_reads(const fs::path& path, const kiln::io::ImageSelection& selection,
                                  const std::vector<std::string>& channels_wanted = {}) {
  SCOPED_TRACE(path.string());
  const Reference ref = reference(path, selection);
  if (ref.deep) {
    try {
      kiln::io::read_image(path, selection);
      ADD_FAILURE() << "a deep image was read";
    } catch (const kiln::Error& e) {
      EXPECT_EQ(e.code(), kiln::ExitCode::InvalidInput) << e.what();
      EXPECT_NE(std::string(e.what()).find("deep images are not supported"), std::string::npos) << e.what();
    }
    return;
  }
  const kiln::io::Image image = kiln::io::read_image(path, selection);
  const kiln::io::ImageInfo info = kiln::io::image_info(path, selection);
  EXPECT_EQ(info.channels, image.channels);
  ASSERT_EQ(image.width, ref.width);
  ASSERT_EQ(image.height, ref.height);
  std::vector<std::string> ref_names;
  for (const auto& [name, plane] : ref.planes) ref_names.push_back(name);
  std::vector<std::string> read = image.channels;
  std::sort(read.begin(), read.end());
  ASSERT_EQ(read, ref_names);
  if (!channels_wanted.empty()) {
    EXPECT_EQ(image.channels, channels_wanted);
  }
  const std::size_t nc = image.channel_count(), texels = std::size_t(image.width) * image.height;
  for (std::size_t c = 0; c < nc; ++c) {
    const std::vector<float>& plane = ref.planes.at(image.channels[c]);
    std::size_t differ = 0, first = 0;
    for (std::size_t t = 0; t < texels; ++t) {
      if (std::memcmp(&plane[t], &image.pixels[t * nc + c], sizeof(float)) == 0) continue;
      if (differ++ == 0) first = t;
    }
    EXPECT_EQ(differ, 0u) << image.channels[c] << ": first at texel " << first;
  }
}

// What kiln reads by default of the files ../shared holds, by their names (exrheader's listing):
// the hand-written answer the reference's rule must give.
const std::map<std::string, std::vector<std::string>> kDefaults = {
    {"Beachball/singlepart.0001.exr", {"R", "G", "B", "A"}},  // view right: not left.*, not Z or the layers
    {"Beachball/multipart.0001.exr", {"R", "G", "B", "A"}},   // part 0, rgba_right
    {"MultiView/Adjuster.exr", {"R", "G", "B"}},              // view center
    {"MultiView/Fog.exr", {"Y"}},                             // view left: not right.Y
    {"LuminanceChroma/Flowers.exr", {"R", "G", "B"}},         // Y, RY, BY through RgbaInputFile
    {"MultiResolution/KernerEnvCube.exr", {"R", "G", "B", "A"}},
    {"TestImages/BrightRingsNanInf.exr", {"R", "G", "B"}},
};

}  // namespace

TEST(OpenExrImages, EveryValidImageReadsByDefaultAsOpenExrReadsIt) {
  if (!fs::is_directory(corpus())) GTEST_SKIP() << "no openexr-images at " << corpus();
  const auto files = files_under(corpus(), false);
  ASSERT_FALSE(files.empty());
  for (const auto& file : files) {
    const std::string name = fs::relative(file, corpus()).generic_string();
    const auto wanted = kDefaults.find(name);
    expect_read_as_openexr_reads(file, {}, wanted == kDefaults.end() ? std::vector<std::string>{} : wanted->second);
  }
}

// Views, layers, channels and parts chosen otherwise, against the same reference.
TEST(OpenExrImages, ChosenViewsLayersChannelsAndPartsReadAsOpenExrReadsThem) {
  const fs::path beachball = corpus() / "Beachball" / "singlepart.0001.exr";
  const fs::path parts = corpus() / "Beachball" / "multipart.0001.exr";
  const fs::path fog = corpus() / "MultiView" / "Fog.exr";
  if (!fs::exists(beachball) || !fs::exists(parts) || !fs::exists(fog))
    GTEST_SKIP() << "no Beachball or MultiView images at " << corpus();
  kiln::io::ImageSelection left;
  left.view = "left";
  expect_read_as_openexr_reads(beachball, left, {"R", "G", "B", "A"});  // stored left.R, ...
  kiln::io::ImageSelection forward = left;
  forward.layer = "forward";  // forward.left.u, forward.left.v
  expect_read_as_openexr_reads(beachball, forward, {"forward.u", "forward.v"});
  kiln::io::ImageSelection depth;
  depth.channels = {"Z", "B"};
  expect_read_as_openexr_reads(beachball, depth, {"Z", "B"});
  kiln::io::ImageSelection right;
  right.view = "right";
  expect_read_as_openexr_reads(fog, right, {"Y"});  // stored right.Y
  kiln::io::ImageSelection fourth;
  fourth.part_index = 4;  // rgba_left
  expect_read_as_openexr_reads(parts, fourth, {"R", "G", "B", "A"});
  kiln::io::ImageSelection named;
  named.part_name = "rgba_left";  // the same part by its name
  EXPECT_EQ(kiln::io::read_image(parts, named).pixels, kiln::io::read_image(parts, fourth).pixels);
}

TEST(OpenExrImages, EveryDamagedFileIsRefusedSayingWhichFile) {
  if (!fs::is_directory(corpus() / "Damaged")) GTEST_SKIP() << "no openexr-images/Damaged at " << corpus();
  const auto files = files_under(corpus(), true);
  ASSERT_FALSE(files.empty());
  for (const auto& file : files) {
    for (const auto& selection : {kiln::io::ImageSelection{}, kiln::io::ImageSelection::every_channel()}) {
      try {
        kiln::io::read_image(file, selection);
        ADD_FAILURE() << file << " was read";
      } catch (const kiln::Error& e) {
        EXPECT_TRUE(e.code() == kiln::ExitCode::IoError || e.code() == kiln::ExitCode::InvalidInput)
            << file << ": exit " << int(e.code()) << ": " << e.what();
        EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
      }
    }
  }
}
