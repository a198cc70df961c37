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

InputInfo PlanInputs::input(const job::Entry& e, std::string_view key) const {
  InputInfo info;
  const std::string& name = e.text(key);
  if (const job::Entry* producer = job->find(name)) {
    info.producer = producer;
    info.what = concat("bake.", name);
    if (auto r = results.find(name); r != results.end()) info.shape = r->second;
    return info;
  }
  if (const io::Image* held = job->held_image(e, key)) {
    info.what = name;
    info.shape = {held->width, held->height, held->channels};
    return info;
  }
  info.files = job->input_files(e, key);
  info.what = info.files.size() == 6 ? job->input_path(e, key).string() : info.files[0].string();
  const io::ImageInfo header = io::image_info(info.files[0]);
  info.shape = {header.width, header.height * int(info.files.size()), header.channels};
  if (info.files.size() == 1) info.envmap = io::read_exr_envmap(info.files[0]);
  return info;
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
  if (auto r = in.entries.find(name); r != in.entries.end()) return {&r->second->image, concat("bake.", name), false};
  if (const io::Image* held = in.job->held_image(e, key)) return {held, name, true};
  const auto path = in.job->input_path(e, key);
  storage = io::read_image(path);
  return {&storage, path.string(), true};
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
