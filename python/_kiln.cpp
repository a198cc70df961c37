// kiln._kiln: the library's entry point (kiln/kiln.h) for Python. python/kiln/__init__.py builds
// the public API on it (a function per kind, its help, the exception classes); this file only
// converts: numpy arrays to held images and results to arrays, kiln::Error to those classes.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <cstring>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <type_traits>

#include "kiln/bakers/baker.h"
#include "kiln/cache/http.h"
#include "kiln/core/formats.h"
#include "kiln/core/text.h"
#include "kiln/core/version.h"
#include "kiln/io/exr.h"
#include "kiln/kiln.h"

namespace py = pybind11;

namespace {

const char* type_word(kiln::job::ValueType t) {
  using T = kiln::job::ValueType;
  switch (t) {
    case T::Int: return "int";
    case T::Number: return "number";
    case T::Bool: return "bool";
    case T::Enum: return "enum";
    case T::Size: return "size";
    case T::Vector: return "vector";
    case T::WordOrInt: return "word_or_int";
    case T::Input: return "input";
    case T::Words: return "words";
    case T::Names: return "names";
    case T::NameOrIndex: return "name_or_index";
    default: return "string";
  }
}

// Every kind's schema: what __init__.py makes kiln.noise(...) and the others, and their help, from.
py::list kinds() {
  py::list out;
  for (const auto& baker : kiln::bakers::all_bakers()) {
    py::list keys;
    for (const auto& k : kiln::job::kind_keys(baker.schema)) {
      if (k.name == "kind" || k.name == "output" || !k.retired.empty()) continue;
      py::dict key;
      key["name"] = k.name;
      key["type"] = type_word(k.type);
      key["help"] = k.help;
      key["units"] = k.units;
      key["allowed"] = k.allowed();
      key["default"] = k.default_text;
      key["choices"] = k.choices;
      key["required"] = k.required;
      keys.append(key);
    }
    py::dict kind;
    kind["kind"] = baker.schema.kind;
    kind["summary"] = baker.schema.summary;
    kind["keys"] = keys;
    out.append(kind);
  }
  return out;
}

py::list exit_codes() {
  py::list out;
  for (const auto& c : kiln::exit_codes()) out.append(py::make_tuple(int(c.code), c.name, c.meaning));
  return out;
}

// Integers through unorm_value, as an image file of that type reads (kiln/io/image.h).
template <typename T>
void copy_texels(const py::buffer_info& b, float* out) {
  const auto* base = static_cast<const char*>(b.ptr);
  const py::ssize_t h = b.shape[0], w = b.shape[1], c = b.ndim == 3 ? b.shape[2] : 1;
  const py::ssize_t sc = b.ndim == 3 ? b.strides[2] : 0;
  for (py::ssize_t y = 0; y < h; ++y)
    for (py::ssize_t x = 0; x < w; ++x)
      for (py::ssize_t k = 0; k < c; ++k) {
        T v;
        std::memcpy(&v, base + y * b.strides[0] + x * b.strides[1] + k * sc, sizeof(T));
        if constexpr (std::is_integral_v<T>)
          *out++ = kiln::io::unorm_value(v);
        else
          *out++ = float(v);
      }
}

// A numpy array (H, W) or (H, W, C), C = 1..4, as a held image: copied once, whatever its
// strides, from float32, float64, uint8 (v / 255) or uint16 (v / 65535), as an image file of
// that type reads. Its channels are named `names` (a kiln.Image's own), else Y, Y A, R G B or
// R G B A by their count.
std::shared_ptr<const kiln::io::Image> held_image(const std::string& key, const py::array& array,
                                                  const std::vector<std::string>& names) {
  const py::buffer_info b = array.request();
  auto refuse = [&](const std::string& why) {
    throw kiln::Error(kiln::ExitCode::BadUsage, kiln::concat(key, "=: ", why));
  };
  if (b.ndim != 2 && b.ndim != 3) refuse(kiln::concat("an image array is (H, W) or (H, W, C); got ", b.ndim, " axes"));
  const py::ssize_t c = b.ndim == 3 ? b.shape[2] : 1;
  if (c < 1 || c > 4) refuse(kiln::concat("an image array has 1 to 4 channels (its last axis); got ", c));
  if (b.shape[0] < 1 || b.shape[1] < 1) refuse("the image array is empty");
  auto image = std::make_shared<kiln::io::Image>();
  if (b.shape[0] > (1 << 30) || b.shape[1] > (1 << 30))
    throw kiln::Error(kiln::ExitCode::Unsupported,
                      kiln::concat(key, "=: ", b.shape[1], "x", b.shape[0], " is larger than any image kiln bakes"));
  image->height = int(b.shape[0]);
  image->width = int(b.shape[1]);
  static const std::vector<std::vector<std::string>> by_count = {
      {"Y"}, {"Y", "A"}, {"R", "G", "B"}, {"R", "G", "B", "A"}};
  image->channels = names.size() == std::size_t(c) ? names : by_count[c - 1];
  const std::size_t values = std::size_t(b.shape[0]) * std::size_t(b.shape[1]) * std::size_t(c);
  try {
    image->pixels.resize(values);
  } catch (const std::bad_alloc&) {
    throw kiln::Error(kiln::ExitCode::Unsupported,
                      kiln::concat(key, "=: a ", b.shape[1], "x", b.shape[0], " image of ", c, " channel(s) takes ",
                                   kiln::human_bytes(double(values) * sizeof(float)),
                                   " as float32, more memory than this process can have"));
  }
  // The buffer protocol's type code, not numpy's descriptor (whose layout numpy 2 changed);
  // kiln/__init__.py has already turned a foreign byte order into this machine's.
  const char code = b.format.empty() ? '?' : b.format.back();
  if (!b.format.empty() && (b.format[0] == '>' || b.format[0] == '!'))
    refuse("a big-endian array: convert it with array.astype(array.dtype.newbyteorder('='))");
  if (code == 'f' && b.itemsize == 4) {
    copy_texels<float>(b, image->pixels.data());
  } else if (code == 'd' && b.itemsize == 8) {
    copy_texels<double>(b, image->pixels.data());
  } else if (code == 'B' && b.itemsize == 1) {
    copy_texels<std::uint8_t>(b, image->pixels.data());
    image->stored_as = "uint8";
  } else if (code == 'H' && b.itemsize == 2) {
    copy_texels<std::uint16_t>(b, image->pixels.data());
    image->stored_as = "uint16";
  } else {
    refuse(kiln::concat("an image array is float32, float64, uint8 or uint16; got ",
                        py::str(array.dtype()).cast<std::string>()));
  }
  return image;
}

// The result as a numpy array (H, W, C) that owns its pixels: moved, not copied.
py::array to_array(kiln::io::Image&& image) {
  auto* pixels = new kiln::io::Pixels(std::move(image.pixels));
  py::capsule owner(pixels, [](void* p) { delete static_cast<kiln::io::Pixels*>(p); });
  const py::ssize_t nc = py::ssize_t(image.channels.size());
  return py::array_t<float>({py::ssize_t(image.height), py::ssize_t(image.width), nc}, pixels->data(), owner);
}

// The device opens on first use and stays open with the object (kiln/__init__.py keeps one per
// process); every call releases the GIL while kiln works.
class PySession {
 public:
  PySession(const std::string& device, bool validation, const std::string& memory_budget, int threads) {
    kiln::SessionOptions options;
    options.device = kiln::device_options({.device = device,
                                           .device_spelled = kiln::concat("device='", device, "'"),
                                           .validation = validation,
                                           .memory_budget = memory_budget,
                                           .memory_budget_spelled = "memory_budget="});
    validation_ = options.device.validation;
    options.log.writes = false;                              // the report lists them
    options.log.on_warning = [this](const std::string& m) {  // raised as Python warnings after the call
      std::lock_guard<std::mutex> lock(warnings_mutex_);
      warnings_.push_back(m);
    };
    options.threads = threads;
    options.device.stop = &stop_;
    session_ = std::make_unique<kiln::Session>(std::move(options));
  }

  // Runs `work` on a thread of its own without the GIL, while this thread looks for Ctrl-C every
  // 50 ms: on one, the bake stops before its next task and KeyboardInterrupt is raised here.
  // stack_level: the Python frame warnings name (3: the caller of kiln.KIND(), past bake_kind and
  // _call; 2: the caller of kiln.bake()).
  template <typename Work>
  auto interruptible(Work work, int stack_level = 3) -> decltype(work()) {
    stop_ = false;
    auto done = std::async(std::launch::async, std::move(work));
    for (;;) {
      {
        py::gil_scoped_release release;
        if (done.wait_for(std::chrono::milliseconds(50)) == std::future_status::ready) break;
      }
      if (PyErr_CheckSignals() != 0) {  // KeyboardInterrupt (or a handler's exception) is set
        stop_ = true;
        {
          py::gil_scoped_release release;
          done.wait();
        }
        try {
          done.get();
        } catch (...) {  // kStopped, or what failed meanwhile: the interrupt wins
        }
        clear_warnings();
        throw py::error_already_set();
      }
    }
    try {
      auto result = done.get();
      warn(stack_level);
      return result;
    } catch (...) {
      clear_warnings();  // the error says what went wrong; its warnings must not reach the next call
      throw;
    }
  }

  void clear_warnings() {
    std::lock_guard<std::mutex> lock(warnings_mutex_);
    warnings_.clear();
  }

  // The warnings of the call, as kiln.KilnWarning (warnings.simplefilter("error") makes them raise).
  void warn(int stack_level) {
    std::vector<std::string> said;
    {
      std::lock_guard<std::mutex> lock(warnings_mutex_);
      said.swap(warnings_);
    }
    py::object category = py::module_::import("kiln._kiln").attr("warning_class");
    for (const auto& m : said)
      if (PyErr_WarnEx(category.ptr(), m.c_str(), stack_level) != 0) throw py::error_already_set();
  }

  // One entry of `kind`, baked in memory: (array, channel names, its cube layout or "", as
  // Baker::result_cube_layout says: what the array is read as when it is passed back).
  // `channels`: the channel names of the arrays that are kiln.Images, by key.
  py::tuple compute(const std::string& kind, const std::vector<std::pair<std::string, std::string>>& flags,
                    const std::map<std::string, py::array>& arrays,
                    const std::map<std::string, std::vector<std::string>>& channels) {
    std::vector<std::pair<std::string, std::string>> given = flags;
    kiln::job::HeldImages held;
    for (const auto& [key, array] : arrays) {
      const std::string name = kiln::concat("<array ", key, ">");
      const auto named = channels.find(key);
      held[name] = held_image(key, array, named == channels.end() ? std::vector<std::string>{} : named->second);
      given.emplace_back(key, name);
    }
    std::string layout;
    kiln::io::Image image = interruptible([&] {
      kiln::job::Job job = kiln::oneshot_job(kind, given, {}, kiln::job::Spelling::Keywords, held);
      kiln::io::Image result = session_->compute(job, kind);
      const kiln::job::Entry& entry = job.entries.at(0);
      kiln::io::round_as_stored(result, kiln::pixel_types().value(entry.text("format")));
      const kiln::bakers::Baker* baker = kiln::bakers::find_baker(kind);
      if (baker && baker->result_cube_layout) layout = baker->result_cube_layout(entry);
      return result;
    });
    const std::vector<std::string> names = image.channels;
    return py::make_tuple(to_array(std::move(image)), names, layout);
  }

  // kiln bake: the --json report, as text.
  std::string bake(const std::string& job_file, const std::vector<std::string>& targets,
                   const std::vector<std::string>& sets, const std::optional<std::string>& output_dir, bool force,
                   bool dry_run, const std::string& shard, int shard_count, bool allow_outside,
                   const std::vector<std::string>& cache, const std::string& cache_max_size, bool no_cache,
                   const std::string& cache_timeout, const std::string& cache_ca) {
    // The environment (KILN_CACHE, the shard variables) is read here, with the GIL held: a Python
    // thread may be setting os.environ meanwhile.
    kiln::BakeOptions options;
    options.force = force;
    options.dry_run = dry_run;
    std::tie(options.shard, options.shards) =
        kiln::plan::parse_shard(shard, shard_count, kiln::job::Spelling::Keywords);
    std::vector<std::string> spelled;
    for (const auto& c : cache) spelled.push_back(kiln::concat("cache='", kiln::cache::redact_url(c), "'"));
    kiln::apply_cache({.locations = cache,
                       .locations_spelled = spelled,
                       .max_size = cache_max_size,
                       .max_size_spelled = "cache_max_size=",
                       .disabled = no_cache,
                       .disabled_spelled = "cache=False",
                       .folder_advice = "cache=[FOLDER, URL]",
                       .timeout = cache_timeout,
                       .timeout_spelled = "cache_timeout=",
                       .ca = cache_ca,
                       .ca_spelled = "cache_ca="},
                      options);
    return interruptible(
        [&] {
          const kiln::job::Job job = load(job_file, sets, output_dir, allow_outside);
          return session_->bake(job, targets, options).to_json();
        },
        2);
  }

  // kiln plan --json, as text.
  std::string plan(const std::string& job_file, const std::vector<std::string>& targets,
                   const std::vector<std::string>& sets, const std::optional<std::string>& output_dir, bool force,
                   const std::string& shard, int shard_count, bool allow_outside) {
    py::gil_scoped_release release;
    const kiln::job::Job job = load(job_file, sets, output_dir, allow_outside);
    kiln::BakeOptions options;
    options.force = force;
    std::tie(options.shard, options.shards) =
        kiln::plan::parse_shard(shard, shard_count, kiln::job::Spelling::Keywords);
    return kiln::plan_json(session_->plan(job, targets, options));
  }

  // In a forked child: the parent's session is left as it is, never used or closed.
  void abandon() { [[maybe_unused]] kiln::Session* parents = session_.release(); }

  // The device, found without opening it, and the validation layer where asked for: what
  // configure() checks at once.
  std::string device() {
    py::gil_scoped_release release;
    if (validation_) kiln::gpu::Instance probe(true);
    return session_->device().name;
  }

 private:
  bool validation_ = false;
  static kiln::job::Job load(const std::string& job_file, const std::vector<std::string>& sets,
                             const std::optional<std::string>& output_dir, bool allow_outside) {
    kiln::job::ParseOptions parse;
    if (output_dir && output_dir->empty())
      throw kiln::Error(kiln::ExitCode::BadUsage, "output_dir='': an empty path; give the folder, or leave it out");
    if (output_dir) parse.output_dir = *output_dir;
    for (const auto& s : sets) parse.overrides.push_back(kiln::job::parse_override(s, kiln::job::Spelling::Keywords));
    parse.allow_outside = allow_outside;
    parse.spelling = kiln::job::Spelling::Keywords;
    return kiln::load_job(job_file, parse);
  }

  std::atomic<bool> stop_{false};
  std::mutex warnings_mutex_;
  std::vector<std::string> warnings_;
  std::unique_ptr<kiln::Session> session_;
};

}  // namespace

PYBIND11_MODULE(_kiln, m) {
  m.doc() = "kiln's library for Python; use the kiln package, not this module";
  m.attr("version") = kiln::kVersion;
  m.def("kinds", &kinds);
  m.def("exit_codes", &exit_codes);
  m.def("parse_bytes",
        [](const std::string& spelled, const std::string& text) { return kiln::parse_bytes(spelled, text); });
  m.def("devices_json", [] {
    py::gil_scoped_release release;
    return kiln::devices_json(kiln::list_devices(false));
  });

  py::class_<PySession>(m, "Session")
      .def(py::init<const std::string&, bool, const std::string&, int>(), py::arg("device"), py::arg("validation"),
           py::arg("memory_budget"), py::arg("threads"))
      .def("compute", &PySession::compute)
      .def("bake", &PySession::bake)
      .def("plan", &PySession::plan)
      .def("device", &PySession::device)
      .def("abandon", &PySession::abandon);

  // kiln::Error -> the class kiln/__init__.py registered for its exit code, with the CLI's message
  // (and, for a bake that failed midway, its --json report).
  m.attr("error_classes") = py::dict();
  m.attr("warning_class") = py::reinterpret_borrow<py::object>(PyExc_UserWarning);  // kiln/__init__.py sets its own
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const kiln::Error& e) {
      py::dict classes = py::module_::import("kiln._kiln").attr("error_classes");
      py::object cls = classes[py::int_(int(e.code()))];
      py::object report = py::none();
      if (const auto* failed = dynamic_cast<const kiln::BakeFailed*>(&e)) report = py::str(failed->report().to_json());
      py::object error = cls(py::str(e.what()), report);
      PyErr_SetObject(cls.ptr(), error.ptr());
    }
  });
}
