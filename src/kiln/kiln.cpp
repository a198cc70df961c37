// The library's free functions: loading jobs, checking them, listing devices. Session is in
// session/session.cpp.
#include "kiln/kiln.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <map>
#include <set>

#include "kiln/bakers/baker.h"
#include "kiln/cache/http.h"
#include "kiln/core/json.h"
#include "kiln/core/text.h"
#include "kiln/job/graph.h"

namespace kiln {

job::Job load_job(const std::filesystem::path& file, const job::ParseOptions& options) {
  return job::parse_job_file(file, bakers::all_schemas(), options);
}

job::Job oneshot_job(const std::string& kind, const std::vector<std::pair<std::string, std::string>>& flags,
                     const std::filesystem::path& output, job::Spelling style, const job::HeldImages& held) {
  const bakers::Baker* b = bakers::find_baker(kind);
  if (!b) throw Error(ExitCode::BadUsage, concat("unknown kind '", kind, "'"));
  return job::make_oneshot_job(b->schema, flags, output, style, held);
}

gpu::ContextOptions device_options(const DeviceRequest& request) {
  gpu::ContextOptions o;
  auto env = [](const char* name) -> std::string {
    const char* v = std::getenv(name);
    return v ? v : "";
  };
  o.device = !request.device.empty() ? request.device : env("KILN_DEVICE");
  o.device_spelled = !request.device.empty() ? request.device_spelled : concat("KILN_DEVICE=", o.device);
  const std::string v = env("KILN_VALIDATION");
  o.validation = request.validation || (!v.empty() && v != "0" && v != "false");
  if (!request.memory_budget.empty())
    o.memory_budget = parse_bytes(request.memory_budget_spelled, request.memory_budget);
  else if (!env("KILN_MEMORY_BUDGET").empty())
    o.memory_budget = parse_bytes("KILN_MEMORY_BUDGET", env("KILN_MEMORY_BUDGET"));
  return o;
}

namespace {

// "10", "2.5", "10s", "500ms" -> milliseconds, at least 1 ms and at most an hour; exit 1 naming
// the option otherwise.
std::chrono::milliseconds parse_duration(const std::string& option, const std::string& text) {
  std::size_t used = 0;
  double value = -1;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
  }
  const std::string unit = trim(text.substr(std::min(used, text.size())));
  const double ms = unit == "ms"                  ? value
                    : unit == "s" || unit.empty() ? value * 1e3
                    : unit == "min"               ? value * 60e3
                    : unit == "h"                 ? value * 3600e3
                                                  : -1;
  if (!(ms >= 1 && ms <= 3600e3) || text.empty() || !std::isdigit((unsigned char)text[0]))
    throw Error(ExitCode::BadUsage,
                concat(option, option.back() == '=' ? "" : " ", text,
                       ": a time from 1 ms to an hour, as seconds (10, 2.5) or with a unit (500ms, 10s, 2min, 1h)"));
  return std::chrono::milliseconds(std::llround(ms));
}

// A folder name that is surely a URL mistyped ("http:/host", "http//host", "host:8080/kiln"): a
// bake would make that folder and never reach the server.
void require_folder_not_url(const std::string& text, const std::string& spelled) {
  std::string head = text.substr(0, 6);
  for (char& c : head) c = char(std::tolower((unsigned char)c));
  const bool scheme_typo = head.rfind("http:", 0) == 0 || head.rfind("https:", 0) == 0 || head.rfind("http/", 0) == 0;
  // "host:8080/kiln", "user:pw@host/kiln": before the first '/', a user's '@' or a port.
  std::string authority = text.substr(0, text.find('/'));
  const bool userinfo = authority.find('@') != std::string::npos && authority.find(':') != std::string::npos;
  authority = authority.substr(authority.rfind('@') == std::string::npos ? 0 : authority.rfind('@') + 1);
  const auto colon = authority.rfind(':');
  const bool host_port = colon != std::string::npos && colon > 0 && colon + 1 < authority.size() &&
                         std::all_of(authority.begin() + long(colon) + 1, authority.end(),
                                     [](char c) { return std::isdigit((unsigned char)c); });
  // Anything with a password in it ("//u:pw@h", "ftp:/u:pw@h", "u:p/w@h") is no folder either.
  const bool password = cache::redact_url(text) != text;
  if (scheme_typo || userinfo || host_port || password)
    throw Error(ExitCode::BadUsage, concat(spelled, ": a URL mistyped? A remote cache is http://HOST[:PORT][/PREFIX]; ",
                                           "for a folder of that name, write ./", cache::redact_url(text)));
}

// A location with a space at either end (a CI secret pasted with one) is surely a mistake.
void require_trimmed(const std::string& text, const std::string& spelled) {
  if (!text.empty() && (std::isspace((unsigned char)text.front()) || std::isspace((unsigned char)text.back())))
    throw Error(ExitCode::BadUsage, concat(spelled, ": a space at its start or end (pasted with one?)"));
  if (text.find('\0') != std::string::npos)
    throw Error(ExitCode::BadUsage,
                concat(cache::redact_url(concat(spelled.substr(0, spelled.find('\0')), "'")), ": a NUL byte in it"));
}

}  // namespace

void apply_cache(const CacheRequest& request, BakeOptions& options) {
  std::vector<std::string> locations, spelled;  // an empty one (an unset CI secret) is none
  for (std::size_t i = 0; i < request.locations.size(); ++i)
    if (!request.locations[i].empty())
      locations.push_back(request.locations[i]), spelled.push_back(request.locations_spelled[i]);
  if (request.disabled) {
    if (!locations.empty())
      throw Error(ExitCode::BadUsage, concat(request.disabled_spelled, " and ", spelled.front(), ": give one of them"));
    return;
  }
  std::string folder, folder_spelled, url, url_spelled;
  for (std::size_t i = 0; i < locations.size(); ++i) {
    require_trimmed(locations[i], spelled[i]);
    const bool remote = cache::is_url(locations[i]);
    if (!remote) require_folder_not_url(locations[i], spelled[i]);
    std::string& slot = remote ? url : folder;
    if (!slot.empty())
      throw Error(ExitCode::BadUsage,
                  concat(spelled[i], ": a second ", remote ? "URL" : "folder", " (after ",
                         remote ? url_spelled : folder_spelled, "); give at most one folder and one http:// URL"));
    slot = locations[i];
    (remote ? url_spelled : folder_spelled) = spelled[i];
  }
  // KILN_CACHE gives what the flags do not: a folder or a URL of its own kind.
  if (const char* env = std::getenv("KILN_CACHE"); env && *env) {
    const bool remote = cache::is_url(env);
    const std::string env_spelled = concat("KILN_CACHE=", cache::redact_url(env));
    require_trimmed(env, env_spelled);
    if (!remote) require_folder_not_url(env, env_spelled);
    if ((remote ? url : folder).empty())
      (remote ? url : folder) = env, (remote ? url_spelled : folder_spelled) = env_spelled;
  }
  if (!url.empty()) cache::parse_url(url, url_spelled);  // refused now, before anything is baked
  if (!url.empty() && folder.empty()) {
    folder = default_cache_folder().string();
    folder_spelled = concat("the first level of ", url_spelled, ", ", folder);
    if (folder.empty())
      throw Error(ExitCode::BadUsage,
                  concat(url_spelled, ": a remote cache needs a folder as its first level, and ",
                         "neither XDG_CACHE_HOME nor HOME is set: give ", request.folder_advice, " as well"));
  }
  std::error_code ec;
  if (!folder.empty() && std::filesystem::exists(folder, ec) && !std::filesystem::is_directory(folder, ec))
    throw Error(ExitCode::BadUsage, concat(folder_spelled, ": not a folder"));
  options.cache = folder;
  options.cache_remote = url;
  auto env = [](const char* name) -> std::string {
    const char* v = std::getenv(name);
    return v ? v : "";
  };
  if (!request.timeout.empty())
    options.cache_timeout = parse_duration(request.timeout_spelled, request.timeout);
  else if (!env("KILN_CACHE_TIMEOUT").empty())
    options.cache_timeout = parse_duration("KILN_CACHE_TIMEOUT", env("KILN_CACHE_TIMEOUT"));
  // Certificates matter to an https:// server alone: without one, neither is read. A --cache-ca
  // given for one must be there; SSL_CERT_FILE (the environment's, for every program) is the TLS
  // library's to read, and a wrong one is the server's warning, never a failed bake.
  if (ascii_lower(url.substr(0, 8)) == "https://") {
    if (!request.ca.empty() && !std::filesystem::is_regular_file(request.ca, ec))
      throw Error(ExitCode::IoError, concat(request.ca_spelled, request.ca_spelled.back() == '=' ? "" : " ", request.ca,
                                            ": no such file (a PEM file of certificates)"));
    options.cache_ca = !request.ca.empty() ? request.ca : env("SSL_CERT_FILE");
  }
  if (!folder.empty() && request.with_bound) options.cache_max_bytes = cache_max_bytes(request);
}

std::filesystem::path default_cache_folder() {
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  if (xdg && *xdg == '/') return std::filesystem::path(xdg) / "kiln";  // the XDG spec ignores relative ones
  const char* home = std::getenv("HOME");
  if (home && *home) return std::filesystem::path(home) / ".cache" / "kiln";
  return {};
}

std::uint64_t cache_max_bytes(const CacheRequest& request) {
  if (!request.max_size.empty()) return parse_bytes(request.max_size_spelled, request.max_size);
  if (const char* env = std::getenv("KILN_CACHE_MAX_SIZE"); env && *env) return parse_bytes("KILN_CACHE_MAX_SIZE", env);
  return kDefaultCacheBytes;
}

namespace {

// One output re-hashed. A damaged one is marked so in its log, so that the next bake rebakes it
// even where its size and time still match the record (a bit flipped in place, a restore that
// kept the time), as verify's message promises.
VerifiedOutput verify_one(plan::OutputLogs& logs, const std::filesystem::path& file, const std::string& entry) {
  plan::OutputCheck c = logs.check(file, true);
  if (c.state == plan::OutputState::Changed) {
    try {
      plan::mark_damaged(file);
    } catch (const Error& e) {
      c.why += concat(" (and its log could not say so: ", e.what(), ")");
    }
  }
  return {file.string(), entry, c.state, c.why};
}

}  // namespace

std::vector<VerifiedOutput> verify_outputs(const job::Job& job, const std::vector<std::string>& targets) {
  job::plan(job, targets);  // unknown targets refused, as a bake refuses them
  const std::set<std::string> named(targets.begin(), targets.end());
  plan::OutputLogs logs;
  std::vector<VerifiedOutput> out;
  for (const auto& e : job.entries) {
    if (named.empty() ? !e.writes_files() : !named.count(e.name)) continue;
    for (const auto& file : job::entry_files(job, e, bakers::output_parts(e)).all())
      out.push_back(verify_one(logs, file, e.name));
  }
  return out;
}

std::vector<VerifiedOutput> verify_files(const std::vector<std::filesystem::path>& paths) {
  namespace fs = std::filesystem;
  plan::OutputLogs logs;
  std::vector<VerifiedOutput> out;
  std::error_code ec;
  for (const auto& path : paths) {
    if (!fs::exists(path, ec)) {
      out.push_back({path.string(), "", plan::OutputState::Missing, "no such file or folder"});
      continue;
    }
    if (!fs::is_directory(path, ec)) {
      out.push_back(verify_one(logs, path, ""));
      continue;
    }
    // A folder: every output that a log in it, or in a folder below it, records (a job's outputs
    // spread over sub-folders by their paths), in the order of their paths.
    std::vector<fs::path> logged;
    if (fs::exists(path / plan::kOutputLogName, ec)) logged.push_back(path);
    for (fs::recursive_directory_iterator it(path, fs::directory_options::skip_permission_denied, ec), end;
         !ec && it != end; it.increment(ec))
      if (it->is_directory(ec) && fs::exists(it->path() / plan::kOutputLogName, ec)) logged.push_back(it->path());
    std::sort(logged.begin() + (logged.empty() || logged[0] != path ? 0 : 1), logged.end());
    if (logged.empty())
      out.push_back({path.string(), "", plan::OutputState::Unrecorded,
                     concat("a folder with no ", plan::kOutputLogName,
                            " in it or below it: kiln has written no output there (or the logs were removed)")});
    for (const auto& dir : logged)
      for (const auto& [name, record] : plan::read_output_log(dir)) out.push_back(verify_one(logs, dir / name, ""));
  }
  return out;
}

std::string verify_json(const std::vector<VerifiedOutput>& outputs) {
  Json j = {{"outputs", Json::array()}};
  std::map<plan::OutputState, int> counts;
  for (const auto& o : outputs) {
    ++counts[o.state];
    Json one = {{"path", o.path}};
    if (!o.entry.empty()) one["entry"] = o.entry;
    one["status"] = plan::output_states().word(o.state);
    if (!o.reason.empty()) one["reason"] = o.reason;
    j["outputs"].push_back(one);
  }
  for (const auto& word : plan::output_states().words()) j[word] = counts[plan::output_states().value(word)];
  const bool intact = counts[plan::OutputState::Intact] == int(outputs.size());
  j["exit_code"] = intact ? 0 : int(ExitCode::InvalidInput);
  return json_lines(j);
}

std::vector<gpu::DeviceInfo> list_devices(bool validation) {
  gpu::Instance instance(validation);
  return instance.devices();
}

}  // namespace kiln
