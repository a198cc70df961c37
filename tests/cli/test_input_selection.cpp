// Image inputs choose what of a file they read (KEY_channels, KEY_layer, KEY_part, KEY_view), in
// job files and flags, for every baker that reads an image. Each choice is held to the same bake of
// a file that holds only what it should choose, written here: equal outputs, bit for bit.
#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfMultiPartOutputFile.h>
#include <ImfOutputPart.h>
#include <ImfPartType.h>
#include <ImfStandardAttributes.h>

#include <cmath>
#include <map>

#include "cli_support.h"
#include "kiln/io/images.h"

namespace {

using namespace kiln::clitest;
using kiln::concat;

constexpr int kW = 32, kH = 16;

// A distinct smooth plane per name (so that a wrong channel shows), in [0.25, 0.75]: a state
// Gray-Scott keeps bounded too.
std::vector<float> plane(const std::string& name) {
  std::size_t seed = std::hash<std::string>{}(name) % 997;
  std::vector<float> p(std::size_t(kW) * kH);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      p[std::size_t(y) * kW + x] =
          0.5f + 0.25f * float(std::sin(0.3 * x + 0.01 * seed) * std::cos(0.2 * y + 0.002 * seed));
  return p;
}

struct Part {
  std::string name, view;                                   // the part's name and view attributes ("": none)
  std::vector<std::pair<std::string, std::string>> stored;  // channel as stored, and the plane it holds
  std::vector<std::string> views;                           // a multiView attribute
};

// An EXR of float channels through OpenEXR itself (several parts where there are).
void write_parts(const fs::path& path, const std::vector<Part>& parts) {
  std::vector<Imf::Header> headers;
  for (const auto& p : parts) {
    Imf::Header h(kW, kH);
    for (const auto& [name, data] : p.stored) h.channels().insert(name, Imf::Channel(Imf::FLOAT));
    h.setType(Imf::SCANLINEIMAGE);
    if (parts.size() > 1) h.setName(p.name);
    if (!p.view.empty()) h.setView(p.view);
    if (!p.views.empty()) Imf::addMultiView(h, p.views);
    headers.push_back(h);
  }
  Imf::MultiPartOutputFile file(path.c_str(), headers.data(), int(headers.size()));
  for (std::size_t i = 0; i < parts.size(); ++i) {
    std::vector<std::vector<float>> planes;
    Imf::FrameBuffer fb;
    for (const auto& [name, data] : parts[i].stored) planes.push_back(plane(data));
    for (std::size_t c = 0; c < planes.size(); ++c)
      fb.insert(parts[i].stored[c].first,
                Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(planes[c].data()), sizeof(float), sizeof(float) * kW));
    Imf::OutputPart part(file, int(i));
    part.setFrameBuffer(fb);
    part.writePixels(kH);
  }
}

// A plain one-part file of the planes `data`, its channels named `names`.
void write_plain(const fs::path& path, const std::vector<std::string>& names, const std::vector<std::string>& data) {
  Part p;
  for (std::size_t c = 0; c < names.size(); ++c) p.stored.emplace_back(names[c], data[c]);
  write_parts(path, {p});
}

// The test files: a render's layers in one part, a stereo pair in one part, two parts.
void write_inputs(const fs::path& d) {
  write_parts(d / "render.exr", {{"",
                                  "",
                                  {{"R", "r"},
                                   {"G", "g"},
                                   {"B", "b"},
                                   {"A", "a"},
                                   {"Z", "z"},
                                   {"diffuse.R", "dr"},
                                   {"diffuse.G", "dg"},
                                   {"diffuse.B", "db"},
                                   {"spec.R", "sr"},
                                   {"spec.G", "sg"},
                                   {"spec.B", "sb"}},
                                  {}}});
  write_parts(d / "stereo.exr",
              {{"",
                "",
                {{"R", "lr"}, {"G", "lg"}, {"B", "lb"}, {"right.R", "rr"}, {"right.G", "rg"}, {"right.B", "rb"}},
                {"left", "right"}}});
  write_parts(d / "parts.exr", {{"beauty", "", {{"R", "r"}, {"G", "g"}, {"B", "b"}}, {}},
                                {"extra", "", {{"R", "xr"}, {"G", "xg"}, {"B", "xb"}}, {}}});
  write_plain(d / "rgba.exr", {"R", "G", "B", "A"}, {"r", "g", "b", "a"});
  write_plain(d / "diffuse.exr", {"R", "G", "B"}, {"dr", "dg", "db"});
  write_plain(d / "spec_z.exr", {"R", "G"}, {"sb", "z"});
  write_plain(d / "z.exr", {"Y"}, {"z"});
  write_plain(d / "left.exr", {"R", "G", "B"}, {"lr", "lg", "lb"});
  write_plain(d / "right.exr", {"R", "G", "B"}, {"rr", "rg", "rb"});
  write_plain(d / "extra.exr", {"R", "G", "B"}, {"xr", "xg", "xb"});
}

// Channel `name` of an image, alone.
std::vector<float> plane_of(const kiln::io::Image& image, const std::string& name) {
  const auto at = std::find(image.channels.begin(), image.channels.end(), name);
  EXPECT_NE(at, image.channels.end()) << name;
  if (at == image.channels.end()) return {};
  const std::size_t c = std::size_t(at - image.channels.begin()), nc = image.channel_count();
  std::vector<float> out;
  for (std::size_t k = c; k < image.pixels.size(); k += nc) out.push_back(image.pixels[k]);
  return out;
}

kiln::io::Image baked(const fs::path& d, std::vector<std::string> args, const std::string& out) {
  args.insert(args.end(), {"-o", out, "-q"});
  const Outcome r = run_kiln(args, d);
  EXPECT_EQ(r.code, 0) << r.err;
  return r.code == 0 ? kiln::io::read_image(d / out) : kiln::io::Image{};
}

}  // namespace

// One-shot flags: what each choice reads is what a file of only that holds (the output's pixels
// equal), named as the file names it.
TEST(InputSelection, FlagsChooseChannelsLayersPartsAndViews) {
  const fs::path d = scratch("selection_flags");
  write_inputs(d);
  const std::vector<std::string> env = {"envmap", "--from", "latlong", "--allow_aspect", "--size", "8"};
  auto envmap = [&](const std::string& input, std::vector<std::string> choose, const std::string& out) {
    std::vector<std::string> args = env;
    args.insert(args.begin() + 1, input);
    args.insert(args.end(), choose.begin(), choose.end());
    return baked(d, args, out);
  };
  // Defaults: R, G, B and A of the unlayered channels (not Z, not the layers); the default view;
  // the first part.
  const auto rgba = envmap("render.exr", {}, "a.exr");
  EXPECT_EQ(rgba.channels, (std::vector<std::string>{"R", "G", "B", "A"}));
  EXPECT_EQ(rgba.pixels, envmap("rgba.exr", {}, "a_ref.exr").pixels);
  EXPECT_EQ(envmap("stereo.exr", {}, "l.exr").pixels, envmap("left.exr", {}, "l_ref.exr").pixels);
  EXPECT_EQ(envmap("parts.exr", {}, "p.exr").pixels,
            envmap("rgba.exr", {"--input_channels", "R,G,B"}, "p_ref.exr").pixels);
  // Chosen.
  const auto diffuse = envmap("render.exr", {"--input_layer", "diffuse"}, "d.exr");
  EXPECT_EQ(diffuse.channels, (std::vector<std::string>{"diffuse.R", "diffuse.G", "diffuse.B"}));
  EXPECT_EQ(diffuse.pixels, envmap("diffuse.exr", {}, "d_ref.exr").pixels);
  // (The EXR stores its channels by name: Z, then spec.B, whatever order the bake held them in.)
  const auto picked = envmap("render.exr", {"--input_channels", "spec.B,Z"}, "s.exr");
  const auto spec_z = envmap("spec_z.exr", {}, "s_ref.exr");
  EXPECT_EQ(picked.channels.size(), 2u);
  EXPECT_EQ(plane_of(picked, "spec.B"), plane_of(spec_z, "R"));
  EXPECT_EQ(plane_of(picked, "Z"), plane_of(spec_z, "G"));
  EXPECT_EQ(envmap("render.exr", {"--input_layer", "spec", "--input_channels", "B"}, "sb.exr").channels,
            std::vector<std::string>{"spec.B"});
  EXPECT_EQ(envmap("stereo.exr", {"--input_view", "right"}, "r.exr").pixels,
            envmap("right.exr", {}, "r_ref.exr").pixels);
  const auto extra = envmap("parts.exr", {"--input_part", "extra"}, "x.exr");
  EXPECT_EQ(extra.pixels, envmap("extra.exr", {}, "x_ref.exr").pixels);
  EXPECT_EQ(envmap("parts.exr", {"--input_part", "1"}, "x1.exr").pixels, extra.pixels);
  // bump's channel counts within the choice.
  EXPECT_EQ(baked(d, {"bump", "render.exr", "--input_channels", "Z"}, "bz.exr").pixels,
            baked(d, {"bump", "z.exr"}, "bz_ref.exr").pixels);
  EXPECT_EQ(baked(d, {"bump", "render.exr", "--input_layer", "diffuse", "--channel", "2"}, "bd.exr").pixels,
            baked(d, {"bump", "diffuse.exr", "--channel", "2"}, "bd_ref.exr").pixels);
  // A multi-part file read by default says which part it read.
  const Outcome warned = run_kiln({"bump", "parts.exr", "-o", "w.exr"}, d);
  EXPECT_EQ(warned.code, 0) << warned.err;
  EXPECT_CONTAINS(warned.err,
                  "holds 2 parts; --input parts.exr reads part 0 (\"beauty\"); choose another with "
                  "--input_part NAME|INDEX");
}

// A choice the file cannot meet is refused at its key with what the file has (exit 3), before
// anything is baked; no file is written.
TEST(InputSelection, AChoiceTheFileCannotMeetNamesWhatItHas) {
  const fs::path d = scratch("selection_refused");
  write_inputs(d);
  write_plain(d / "blender.exr", {"View.Combined.R", "View.Combined.G", "View.Combined.B", "View.Depth.Z"},
              {"r", "g", "b", "z"});
  const std::vector<std::string> before = listing(d);
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--input_layer", "difuse"},
       "render.exr has no layer \"difuse\" (its unlayered channels are R, G, B, A, Z; its layers are diffuse, spec)"},
      {{"--input_channels", "diffuse.X"},
       "render.exr has no channel \"diffuse.X\"; its channels are R, G, B, A, Z, diffuse.R, diffuse.G, diffuse.B, "
       "spec.R, spec.G, spec.B"},
      {{"--input_view", "left"}, "render.exr holds no views (no multiView attribute)"},
      {{"--input_part", "2"}, "render.exr has no part 2: it has one part, 0 (unnamed)"},
  };
  for (const auto& [choose, says] : cases) {
    std::vector<std::string> args = {"envmap", "render.exr", "--from", "latlong", "--allow_aspect", "-o", "o.exr"};
    args.insert(args.end(), choose.begin(), choose.end());
    const Outcome r = run_kiln(args, d);
    EXPECT_EQ(r.code, 3) << r.err;
    EXPECT_CONTAINS(r.err, concat("kiln: error: ", choose[0], " ", choose[1], ": ", (d / "render.exr").string()));
    EXPECT_CONTAINS(r.err, says);
  }
  Outcome r = run_kiln(
      {"envmap", "stereo.exr", "--from", "latlong", "--allow_aspect", "--input_view", "middle", "-o", "o.exr"}, d);
  EXPECT_EQ(r.code, 3);
  EXPECT_CONTAINS(r.err, "stereo.exr has no view \"middle\"; its views are left, right");
  r = run_kiln({"envmap", "parts.exr", "--from", "latlong", "--allow_aspect", "--input_part", "normals", "-o", "o.exr"},
               d);
  EXPECT_EQ(r.code, 3);
  EXPECT_CONTAINS(r.err, "parts.exr has no part named \"normals\": it has 2 parts, 0 to 1: 0 \"beauty\", 1 \"extra\"");
  // A file of layers alone (as Blender writes them): the default reads nothing, and says what to choose.
  write(d / "job.toml",
        "[bake.e]\nkind = \"envmap\"\ninput = \"blender.exr\"\nfrom = \"latlong\"\nallow_aspect = "
        "true\noutput = \"e.exr\"\n");
  r = run_kiln({"bake", "job.toml"}, d);
  EXPECT_EQ(r.code, 3);
  EXPECT_CONTAINS(r.err, "job.toml:3:9: error: bake.e.input = \"blender.exr\": ");
  EXPECT_CONTAINS(r.err,
                  "blender.exr has no unlayered channels to read by default (its layers are View.Combined, "
                  "View.Depth); choose a layer with input_layer = LAYER, or channels with input_channels = NAMES");
  EXPECT_EQ(run_kiln({"check", "job.toml"}, d).code, 3);  // kiln check says it too
  fs::remove(d / "job.toml");
  // More channels than an environment holds: said at the key, with what was read.
  r = run_kiln({"envmap", "render.exr", "--from", "latlong", "--allow_aspect", "--input_channels", "R,G,B,A,diffuse.R",
                "-o", "o.exr"},
               d);
  EXPECT_EQ(r.code, 3);
  EXPECT_CONTAINS(r.err,
                  "--input render.exr: names " + (d / "render.exr").string() +
                      ", which is read as 5 channels (R, G, B, A, diffuse.R), but an environment map has 1 to 4");
  EXPECT_EQ(listing(d), before);
}

// In a job file, for the inputs of rd and preview too; the choice is in the recipe, so changing it
// rebakes, and nothing else does.
TEST(InputSelection, JobKeysReachEveryImageInputAndTheRecipe) {
  const fs::path d = scratch("selection_job");
  write_inputs(d);
  write_plain(d / "state.exr", {"R", "G", "B", "state.U", "state.V"}, {"r", "g", "b", "sr", "sg"});
  write_plain(d / "uv.exr", {"U", "V"}, {"sr", "sg"});
  write_plain(d / "derivs.exr", {"R", "G", "B", "bump.dDdu", "bump.dDdv"}, {"r", "g", "b", "dr", "dg"});
  write_plain(d / "dd.exr", {"dDdu", "dDdv"}, {"dr", "dg"});
  env_image(d, "sky.exr", 32, 16);
  const std::string rd = "kind = \"rd\"\nmodel = \"gray-scott\"\nsize = [32, 16]\nsteps = 3\n";
  const std::string preview = "kind = \"preview\"\ninput = \"sky.exr\"\nsize = 16\nsamples = 1\n";
  write(d / "job.toml", "[bake.a]\n" + rd + "init = \"state.exr\"\ninit_layer = \"state\"\noutput = \"a.exr\"\n" +
                            "[bake.b]\n" + rd + "init = \"uv.exr\"\noutput = \"b.exr\"\n" + "[bake.c]\n" + preview +
                            "bump = \"derivs.exr\"\nbump_layer = \"bump\"\noutput = \"c.exr\"\n" + "[bake.e]\n" +
                            preview + "bump = \"dd.exr\"\noutput = \"e.exr\"\n" +
                            "[bake.f]\nkind = \"envmap\"\ninput = \"render.exr\"\ninput_layer = \"diffuse\"\nfrom = "
                            "\"latlong\"\nallow_aspect = true\nsize = 8\noutput = \"f.exr\"\n");
  Outcome r = run_kiln({"bake", "job.toml", "-q"}, d);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(kiln::io::read_image(d / "a.exr").pixels, kiln::io::read_image(d / "b.exr").pixels);
  EXPECT_EQ(kiln::io::read_image(d / "c.exr").pixels, kiln::io::read_image(d / "e.exr").pixels);
  r = run_kiln({"bake", "job.toml", "-n", "--set", "f.input_layer=spec"}, d);
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_CONTAINS(r.out, "f: bake (key input_layer changed)");
  EXPECT_CONTAINS(r.out, "a: up to date");
  r = run_kiln({"bake", "job.toml", "-n", "--set", "a.init_channels=[\"V\",\"U\"]"}, d);
  EXPECT_CONTAINS(r.out, "a: bake (key init_channels changed)");
  EXPECT_CONTAINS(r.out, "f: up to date");
}
