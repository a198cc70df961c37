#include "kiln/bakers/baker.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

#include "kiln/core/parallel.h"
#include "kiln/core/text.h"
#include "kiln/io/exr.h"
#include "kiln/io/images.h"

namespace kiln::bakers {

namespace {

using io::SelectionField;

// The keys that choose what of an image input is read, each by the part of the selection it sets.
constexpr std::pair<SelectionField, const char*> kSelectionKeys[] = {{SelectionField::Channels, "_channels"},
                                                                     {SelectionField::Layer, "_layer"},
                                                                     {SelectionField::Part, "_part"},
                                                                     {SelectionField::View, "_view"}};

std::string selection_key(std::string_view key, SelectionField field) {
  for (const auto& [f, suffix] : kSelectionKeys)
    if (f == field) return concat(key, suffix);
  return std::string(key);
}

// A key as the entry's author writes it, for advice: `input_layer = "LAYER"` in a job file,
// `--input_layer LAYER` on the command line, `input_layer="LAYER"` in Python.
std::string advised(const job::Entry& e, const std::string& key, const std::string& value) {
  if (!e.pos.file.empty()) return concat(key, " = ", value);
  return e.spelling == job::Spelling::Keywords ? concat(key, "=", value) : concat("--", key, " ", value);
}

// A selection the image cannot meet, at the key that made it (or, for the defaults, at the input
// key, with the keys that choose otherwise), exit 3: "bake.a.input_layer = "x": f.exr has no ...".
Error selection_error(const job::Entry& e, std::string_view key, const io::SelectionError& error) {
  const std::string chose = selection_key(key, error.field());
  const std::string at = e.given(chose) ? chose : std::string(key);
  std::string text = concat(e.spelled(at), ": ", error.message());
  if (at == key && error.field() == SelectionField::Layer)
    text += concat("; choose a layer with ", advised(e, selection_key(key, SelectionField::Layer), "LAYER"),
                   ", or channels with ", advised(e, selection_key(key, SelectionField::Channels), "NAMES"));
  const job::Setting& setting = e.setting(at);
  const Error located =
      setting.pos.line > 0 && !setting.overridden ? job_error(setting.pos, text) : Error(ExitCode::InvalidInput, text);
  return located.with_code(ExitCode::InvalidInput);
}

// The channels of an image kiln holds (an entry's result, an array) that a selection reads: such an
// image has one part and one view.
std::vector<std::string> held_channels(const std::vector<std::string>& channels, const io::ImageSelection& s,
                                       const std::string& what) {
  io::require_single_image(s, what);
  return io::select_channels(channels, s, what);
}

}  // namespace

job::SettingsKeys<SurfaceSize> surface_keys(const char* radius_help) {
  // Kernels take them as float: the range keeps their squares and ratios well inside its range.
  job::SettingsKeys<SurfaceSize> keys;
  keys.bind(&SurfaceSize::radius, {.name = "radius",
                                   .type = job::ValueType::Number,
                                   .help = radius_help,
                                   .default_text = "1",
                                   .min = 1e-6,
                                   .max = 1e6,
                                   .units = "world units"})
      .bind(&SurfaceSize::minor_radius, {.name = "minor_radius",
                                         .type = job::ValueType::Number,
                                         .help = "torus tube radius",
                                         .default_text = "0.25",
                                         .min = 1e-6,
                                         .max = 1e6,
                                         .units = "world units"});
  return keys;
}

void insert_keys_after(std::vector<job::KeyDef>& keys, std::string_view after, const std::vector<job::KeyDef>& more) {
  const auto at = std::find_if(keys.begin(), keys.end(), [&](const job::KeyDef& k) { return k.name == after; });
  keys.insert(at == keys.end() ? at : at + 1, more.begin(), more.end());
}

std::vector<job::KeyDef> image_input_keys(const job::KeyDef& input) {
  using job::ValueType;
  const std::string& k = input.name;
  return {
      input,
      {.name = k + "_channels",
       .type = ValueType::Names,
       .help = concat("the channels of ", k, " to read, by name, in this order (within ", k,
                      "_layer where it is given): e.g. diffuse.R,diffuse.G,diffuse.B; default: R, G, B (and A) where "
                      "the image has them, else all its unlayered channels"),
       .max_len = 64},
      {.name = k + "_layer",
       .type = ValueType::String,
       .help = concat("the layer of ", k,
                      " to read (e.g. diffuse: its R, G, B (and A), or else all its channels; or "
                      "the ones ",
                      k, "_channels names in it); default: the unlayered channels")},
      {.name = k + "_part",
       .type = ValueType::NameOrIndex,
       .help = concat("the part of a multi-part EXR ", k,
                      " to read: its name, or its index (0, the default, is the "
                      "first)"),
       .min = 0,
       .max = 2147483647},
      {.name = k + "_view",
       .type = ValueType::String,
       .help = concat("the view of a multi-view EXR ", k,
                      " to read (a name of its multiView attribute); default: the "
                      "first, its default view")},
  };
}

std::vector<job::KeyDef> with_image_inputs(std::vector<job::KeyDef> keys,
                                           std::initializer_list<std::string_view> inputs) {
  std::vector<job::KeyDef> out;
  for (auto& k : keys) {
    if (std::find(inputs.begin(), inputs.end(), k.name) == inputs.end()) {
      out.push_back(std::move(k));
      continue;
    }
    for (auto& group : image_input_keys(k)) out.push_back(std::move(group));
  }
  return out;
}

io::ImageSelection input_selection(const job::Entry& e, std::string_view key) {
  io::ImageSelection s;
  const std::string channels = selection_key(key, SelectionField::Channels),
                    layer = selection_key(key, SelectionField::Layer), part = selection_key(key, SelectionField::Part),
                    view = selection_key(key, SelectionField::View);
  if (e.has(channels)) s.channels = e.setting(channels).value.words;
  if (e.has(layer)) s.layer = e.text(layer);
  if (e.has(part)) {
    if (e.text(part).empty())
      s.part_index = static_cast<int>(e.integer(part));
    else
      s.part_name = e.text(part);
  }
  if (e.has(view)) s.view = e.text(view);
  return s;
}

InputInfo PlanInputs::input(const job::Entry& e, std::string_view key) const {
  InputInfo info;
  const std::string& name = e.text(key);
  const io::ImageSelection selection = input_selection(e, key);
  try {
    if (const job::Entry* producer = job->find(name)) {
      info.producer = producer;
      info.what = concat("bake.", name);
      if (auto r = results.find(name); r != results.end()) {
        info.shape = r->second;
        info.shape.channels = held_channels(info.shape.channels, selection, info.what);
      } else {
        io::require_single_image(selection, info.what);  // evaluated by its user: its channels are its own
      }
      return info;
    }
    if (const io::Image* held = job->held_image(e, key)) {
      info.what = name;
      info.shape = {held->width, held->height, held_channels(held->channels, selection, info.what)};
      return info;
    }
    info.files = job->input_files(e, key);
    info.what = info.files.size() == 6 ? job->input_path(e, key).string() : info.files[0].string();
    const io::ImageInfo header = io::image_info(info.files[0], selection, device.memory_budget);
    info.shape = {header.width, header.height * int(info.files.size()), header.channels};
    if (info.files.size() == 1) info.envmap = header.envmap;
    if (header.parts > 1 && !selection.part_chosen())
      log.warn(concat(info.files[0].string(), " holds ", header.parts, " parts; ", e.spelled(key), " reads part 0",
                      header.part_name.empty() ? "" : concat(" (\"", header.part_name, "\")"), "; choose another with ",
                      advised(e, selection_key(key, SelectionField::Part), "NAME|INDEX")));
    return info;
  } catch (const io::SelectionError& error) {
    throw selection_error(e, key, error);
  }
}

std::uint64_t BakePlan::device_bytes() const {
  std::uint64_t most = 0;
  for (const auto& phase : phases) most = std::max(most, phase.device_bytes());
  return most;
}

void require_input_size(const job::Entry& e, std::string_view key, const InputInfo& input, int width, int height,
                        const std::string& but) {
  if (input.shape.width <= 0 || (input.shape.width == width && input.shape.height == height)) return;
  throw e
      .key_error(key,
                 concat("names ", input.what, ", which is ", input.shape.width, "x", input.shape.height, ", but ", but))
      .with_code(ExitCode::InvalidInput);
}

void require_input_channels(const job::Entry& e, std::string_view key, const InputInfo& input, std::size_t channels,
                            const std::string& but) {
  if (input.shape.width <= 0 || input.shape.channels.size() >= channels) return;
  throw e
      .key_error(key, concat("names ", input.what, ", which has ", input.shape.channels.size(), " channel",
                             input.shape.channels.size() == 1 ? "" : "s", ", but ", but))
      .with_code(ExitCode::InvalidInput);
}

job::OutputSet output_parts(const job::Entry& e) {
  const Baker* baker = find_baker(e.kind);
  if (baker && baker->schema.outputs) return baker->schema.outputs(e);
  return {job::OutputPart{}};
}

InputImage input_image(const job::Entry& e, std::string_view key, const BakeInputs& in, io::Image& storage) {
  const std::string& name = e.text(key);
  const io::ImageSelection selection = input_selection(e, key);
  try {
    // An image kiln holds, as its selection reads it: itself where that is all of it, else a copy.
    auto held = [&](const io::Image& image, const std::string& what, bool from_file) -> InputImage {
      const std::vector<std::string> channels = held_channels(image.channels, selection, what);
      if (channels == image.channels) return {&image, what, from_file};
      storage = io::with_channels(image, channels);
      return {&storage, what, from_file};
    };
    if (auto r = in.entries.find(name); r != in.entries.end())
      return held(r->second->image, concat("bake.", name), false);
    if (const io::Image* image = in.job->held_image(e, key)) return held(*image, name, true);
  } catch (const io::SelectionError& error) {
    throw selection_error(e, key, error);
  }
  const auto path = in.job->input_path(e, key);
  storage = read_input_file(e, key, path);
  return {&storage, path.string(), true};
}

io::Image read_input_file(const job::Entry& e, std::string_view key, const std::filesystem::path& file) {
  try {
    // The budget was held to the header when the entry was planned.
    return io::read_image(file, input_selection(e, key));
  } catch (const io::SelectionError& error) {
    throw selection_error(e, key, error);
  }
}

void require_finite(const io::Image& image, int channel, const std::string& what, const std::string& why) {
  const std::size_t nc = image.channel_count(), texels = std::size_t(image.width) * image.height;
  std::size_t first = std::numeric_limits<std::size_t>::max();  // first bad value's index
  std::mutex mutex;
  parallel_for(texels, [&](std::size_t begin, std::size_t end) {
    for (std::size_t k = begin * nc; k < end * nc; ++k) {
      if (std::isfinite(image.pixels[k]) || (channel >= 0 && k % nc != std::size_t(channel))) continue;
      std::lock_guard<std::mutex> lock(mutex);
      first = std::min(first, k);
      return;
    }
  });
  if (first == std::numeric_limits<std::size_t>::max()) return;
  const std::size_t texel = first / nc;
  const float v = image.pixels[first];
  throw Error(ExitCode::InvalidInput,
              concat(what, ": texel (", texel % image.width, ", ", texel / image.width, ") of channel ",
                     image.channels[first % nc], " is ", std::isnan(v) ? "NaN" : "infinite", "; ", why));
}

void require_export_bits(const job::Entry& e) {
  const long long bits = e.integer("export_bits");
  if (bits != 8 && bits != 16) throw e.key_error("export_bits", concat("must be 8 or 16 (got ", bits, ")"));
}

}  // namespace kiln::bakers
