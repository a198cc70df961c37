#pragma once
// What every baker provides: its kind's schema, the files an entry writes, and a bake in two
// phases. prepare() works out the plan from the entry's keys and its inputs' shapes alone (the
// result's shape, every device buffer, the bands, where each output file's pixels come from),
// so that a session can check the whole job against the memory budget before anything runs;
// the run it binds to that plan (BakePlan::run, bind_run) executes it on the device.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <initializer_list>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "kiln/core/log.h"
#include "kiln/gpu/context.h"
#include "kiln/gpu/resources.h"
#include "kiln/io/image.h"
#include "kiln/io/selection.h"
#include "kiln/job/job.h"
#include "kiln/job/settings_keys.h"

namespace kiln::bakers {

// Extra header attributes of an output (units, axes, what made it).
using Header = std::vector<std::pair<std::string, std::string>>;

// An image's size and channels, known before any of its pixels are.
struct ImageShape {
  int width = 0, height = 0;
  std::vector<std::string> channels;
  std::uint64_t float_bytes() const { return std::uint64_t(width) * height * channels.size() * sizeof(float); }
};

// The curved surfaces' sizes, shared by bump (the surface a map is baked for) and preview (the
// object it is shown on), so that a preview of a bump map on a torus is the bump's torus.
struct SurfaceSize {
  double radius = 1.0;         // sphere and cylinder; a torus's major radius (world units)
  double minor_radius = 0.25;  // a torus's tube (world units)
};
job::SettingsKeys<SurfaceSize> surface_keys(const char* radius_help);
// Inserts `more` into `keys` after the key named `after` (so that --help lists a group in place).
void insert_keys_after(std::vector<job::KeyDef>& keys, std::string_view after, const std::vector<job::KeyDef>& more);

// An image input's key and the keys that choose what of the image it reads, written once for every
// image input (bump's input, an environment's, a preview's bump and height, rd's init and maps):
// KEY_channels (names, within KEY_layer), KEY_layer, KEY_part (a multi-part EXR's part, by name or
// index) and KEY_view (a multi-view EXR's view). docs/CONVENTIONS.md, "Input channels".
std::vector<job::KeyDef> image_input_keys(const job::KeyDef& input);
// `keys`, each Input key named in `inputs` followed by its selection keys (image_input_keys).
std::vector<job::KeyDef> with_image_inputs(std::vector<job::KeyDef> keys,
                                           std::initializer_list<std::string_view> inputs);
// The selection an entry's keys make for its image input `key` (none given: the defaults).
io::ImageSelection input_selection(const job::Entry& e, std::string_view key);

// What an Input key names, as a plan sees it: another entry's planned result, or a file's header.
struct InputInfo {
  const job::Entry* producer = nullptr;      // the entry that makes it; null for a file
  ImageShape shape;                          // six {face} files: stacked, N x 6N
  std::vector<std::filesystem::path> files;  // a file: one, or the six of a {face} path
  std::string envmap;                        // a file's OpenEXR envmap attribute ("latlong", "cube", "")
  std::string what;                          // for messages: "bake.NAME" or the path
};
// Its shape's channels are those the input's selection reads (input_selection), and a file's
// header has been checked against its size, kiln's limits and the memory budget.

// What prepare() may know: the job, the device's limits, and the plans of the entries used.
struct PlanInputs {
  const job::Job* job = nullptr;
  gpu::DeviceProfile device;
  std::map<std::string, ImageShape> results;       // planned results of the entries this one uses
  std::map<std::string, const job::Entry*> fused;  // entries this baker evaluates itself (Baker::fuses)
  Log log;                                         // for warnings about the inputs
  // The Input key's source; reads a file's header (exit 2 when it is missing or unreadable).
  InputInfo input(const job::Entry& e, std::string_view key) const;
};

// Where one output part's pixels come from: rows of the result, or the run itself, which streams
// the part through its OutputSink while it runs (a sequence's frames).
struct PartSource {
  int first_row = 0, rows = -1;  // rows of the result (-1: all from first_row)
  bool streamed = false;
};

// The result of one entry, kept in memory for the entries that use it.
struct TaskResult {
  io::Image image;
  double gpu_ms = 0;  // device time of the entry's dispatches
  Header header;
  // For entries with an `export` key: the image to store as 8/16-bit integers, values in [0, 1].
  std::optional<io::Image> export_image;
  std::string envmap;  // OpenEXR's envmap attribute for the output: "latlong", "cube" or ""
};

// Receives the parts a run streams (PartSource::streamed) as it makes them, so that frames
// written before a later failure stay complete.
class OutputSink {
 public:
  virtual ~OutputSink() = default;
  // `exported` goes to the part's export file, where the export path holds the placeholder too.
  // `envmap` is OpenEXR's envmap attribute for the part ("cube", "latlong" or "").
  virtual void write(std::size_t part, const io::Image& image, const Header& header, const io::Image* exported,
                     const std::string& envmap = "") = 0;
  // A part that is one file of several levels (a specular chain): a tiled, mip-mapped EXR, levels[k]
  // of max(1, W >> k) x max(1, H >> k) texels down to 1x1.
  virtual void write_levels(std::size_t part, const std::vector<io::Image>& levels, const Header& header,
                            const std::string& envmap) = 0;
};

struct BakeInputs {
  std::map<std::string, const TaskResult*> entries;  // results of the entries this one uses
  std::map<std::string, const job::Entry*> fused;    // entries this baker evaluates itself (Baker::fuses)
  const job::Job* job = nullptr;                     // for file inputs and entry lookups
  OutputSink* sink = nullptr;                        // null when the bake writes nothing
};

// The run of one entry, bound to its baker's own plan (settings, buffer ids).
using BoundRun = std::function<TaskResult(gpu::Context&, const BakeInputs&, const Log&)>;

struct BakePlan {
  ImageShape result;                    // the image run() returns, for the entries that use it
  std::vector<gpu::BufferList> phases;  // device buffers, phase after phase (a phase's live together)
  std::vector<PartSource> parts;        // one per part of the entry's OutputSet; empty: all the result
  BoundRun run;                         // executes the plan on the device (bind_run sets it)
  std::uint64_t device_bytes() const;   // the largest phase: the most device memory the run holds
};

// A baker's run of its own plan type: prepare() binds one to the plan it made, so that the plan's
// type is checked where it is bound and run() takes it as it is, with no cast.
template <class Plan>
using RunOf = TaskResult (*)(gpu::Context&, const job::Entry&, const Plan&, const BakeInputs&, const Log&);

template <class Plan>
void bind_run(BakePlan& out, const job::Entry& e, Plan plan, RunOf<Plan> run) {
  // The entry outlives its plan (both belong to the session's job); the plan is shared by copies.
  out.run = [&e, plan = std::make_shared<const Plan>(std::move(plan)), run](
                gpu::Context& ctx, const BakeInputs& in, const Log& log) { return run(ctx, e, *plan, in, log); };
}

struct Baker {
  job::KindSchema schema;  // its keys, and the parts of an entry's output (schema.outputs)
  // Plans an entry, with its run bound to the plan (bind_run).
  std::function<BakePlan(const job::Entry&, const PlanInputs&)> prepare;
  // Whether the entry's result is signed by nature (derivatives, signed normals, raw noise): its
  // thumbnails show it in false colour. Unset: it is not (radiance, concentrations).
  std::function<bool(const job::Entry&)> signed_data;
  // What a thumbnail of one of the entry's EXRs shows, from the EXR's pixels (a sequence: the
  // channel its exports show, scaled as they are). Unset: the EXR's first three channels.
  std::function<io::Image(const job::Entry&, const io::Image& exr)> thumbnail_view;
  // Where the entry's result is a cube map, its layout as input_layout names it ("faces": six GL
  // faces stacked, as a cube result is held in memory): what entries that read it, and the Python
  // module's arrays of it, are read as. Unset or "": it is no cube map.
  std::function<std::string(const job::Entry&)> result_cube_layout;
  // True when this baker computes what `consumer` needs from `input`'s recipe itself, in its own
  // pass (a bump map of noise uses the noise's analytic gradient): `input` is then not baked for it.
  std::function<bool(const job::Entry& consumer, const job::Entry& input)> fuses;
};

// The parts of an entry's output (its schema's outputs, or one file).
job::OutputSet output_parts(const job::Entry& e);

// What a run would refuse of an input's shape, refused by prepare() (so that kiln check and -n
// say it before anything is baked), at the key (exit 3): another size than width x height, or
// fewer channels than `channels`. `but` says what the run needs ("the grid is 32x32 (...)").
// An input whose shape is not known before its run (an entry its user evaluates) passes.
void require_input_size(const job::Entry& e, std::string_view key, const InputInfo& input, int width, int height,
                        const std::string& but);
void require_input_channels(const job::Entry& e, std::string_view key, const InputInfo& input, std::size_t channels,
                            const std::string& but);

// The image an Input key names: another entry's result, or its file, read into `storage`, of the
// channels its selection chooses (input_selection). `what` names it for messages ("bake.NAME" or
// the path).
struct InputImage {
  const io::Image* image = nullptr;
  std::string what;
  bool from_file = false;
};
InputImage input_image(const job::Entry& e, std::string_view key, const BakeInputs& in, io::Image& storage);
// A file of an image input, read as its keys select (a cube's {face} files one by one).
io::Image read_input_file(const job::Entry& e, std::string_view key, const std::filesystem::path& file);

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
