#include "kiln/bakers/baker.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

#include "kiln/core/parallel.h"
#include "kiln/core/text.h"
#include "kiln/io/oiio_images.h"

namespace kiln::bakers {

InputImage input_image(const job::Entry& e, std::string_view key, const BakeInputs& in, io::Image& storage) {
  const std::string& name = e.text(key);
  if (auto r = in.entries.find(name); r != in.entries.end()) return {&r->second->image, cat("bake.", name), false};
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
              cat(what, ": texel (", texel % image.width, ", ", texel / image.width, ") of channel ",
                  image.channels[first % nc], " is ", std::isnan(v) ? "NaN" : "infinite", "; ", why));
}

void require_export_bits(const job::Entry& e) {
  const long long bits = e.integer("export_bits");
  if (bits != 8 && bits != 16) throw e.key_error("export_bits", cat("must be 8 or 16 (got ", bits, ")"));
}

}  // namespace kiln::bakers
