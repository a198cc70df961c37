#pragma once
// What every baker provides: its kind's schema and a function that bakes one entry.
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "kiln/core/log.h"
#include "kiln/io/image.h"
#include "kiln/job/job.h"

namespace kiln::gpu {
class Context;
}

namespace kiln::bakers {

// The result of one entry, kept in memory for the entries that use it.
struct TaskResult {
  io::Image image;
  double gpu_ms = 0;                                        // device time of the entry's dispatches
  std::vector<std::pair<std::string, std::string>> header;  // extra EXR attributes (units, axes)
  // For entries with an `export` key: the image to store as 8/16-bit integers, values in [0, 1].
  std::optional<io::Image> export_image;
  std::string envmap;  // OpenEXR's envmap attribute for the output: "latlong", "cube" or ""
  // Where the output path holds `placeholder` ({face}): the files it stands for, each a band of
  // rows of `image`, written to the path with the placeholder replaced by `value`.
  struct Part {
    std::string value;
    int first_row = 0, rows = 0;
  };
  std::string placeholder;
  std::vector<Part> parts;
};

struct BakeInputs {
  std::map<std::string, const TaskResult*> entries;  // results of the entries this one uses
  std::map<std::string, const job::Entry*> fused;    // entries this baker evaluates itself (see Baker::fuses)
  const job::Job* job = nullptr;                     // for file inputs and entry lookups
  // For outputs whose path holds {frame}: writes one frame now (the path with {frame} replaced by
  // `value`), so that frames written before a later failure stay; `exported` goes to the export
  // path (with {frame} replaced too) where the entry has one. Empty when nothing is written.
  std::function<void(const std::string& value, const io::Image& image,
                     const std::vector<std::pair<std::string, std::string>>& header, const io::Image* exported)>
      write_frame;
};

struct Baker {
  job::KindSchema schema;
  std::function<TaskResult(gpu::Context&, const job::Entry&, const BakeInputs&, const Log&)> bake;
  // Device memory the entry's bake needs at most: checked against the budget for every planned
  // entry before the first one runs, so a job that cannot finish writes nothing.
  std::function<std::uint64_t(const job::Entry&, const job::Job&)> device_bytes;
  // True when this baker computes what it needs from `input`'s recipe itself, in its own pass
  // (a bump map of noise uses the noise's analytic gradient): `input` is then not baked for it.
  std::function<bool(const job::Entry& input)> fuses;
  // Where an entry's output path holds a placeholder ({face}, {frame}): the values it takes, so
  // that a plan knows every file a bake writes. Empty (or unset): the path is one file.
  std::function<std::vector<std::string>(const job::Entry&)> parts;
};

// The image an Input key names: another entry's result, or its file, read into `storage`.
// `what` names it for messages ("bake.NAME" or the path).
struct InputImage {
  const io::Image* image = nullptr;
  std::string what;
  bool from_file = false;
};
InputImage input_image(const job::Entry& e, std::string_view key, const BakeInputs& in, io::Image& storage);

// Throws (exit 3) naming the first texel whose value in `channel` (-1: any channel) is NaN or
// infinite: "WHAT: texel (x, y) of channel C is NaN; WHY".
void require_finite(const io::Image& image, int channel, const std::string& what, const std::string& why);

// The `export_bits` key of a kind with integer exports is 8 or 16: a job error otherwise.
void require_export_bits(const job::Entry& e);

// Every kind kiln bakes, in the order `--help` lists them.
const std::vector<Baker>& all_bakers();
const Baker* find_baker(const std::string& kind);
std::vector<job::KindSchema> all_schemas();

}  // namespace kiln::bakers
