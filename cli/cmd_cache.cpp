// kiln cache stats | prune: the shared bake cache folder that --cache DIR (or KILN_CACHE) names.
#include <algorithm>
#include <cstdio>
#include <memory>

#include "kiln/cache/http.h"
#include "kiln/cache/store.h"
#include "kiln/core/json.h"
#include "kiln/core/text.h"
#include "options.h"

namespace kiln::cli {

void add_cache_command(CLI::App& app, Action& action) {
  struct Args {
    CacheOptions cache;
    std::string max_size;
    bool json = false;
  };
  auto args = std::make_shared<Args>();
  CLI::App* cmd = app.add_subcommand("cache", "the shared bake cache (--cache DIR or KILN_CACHE): its size and use");
  cmd->require_subcommand(1);
  // `kiln cache --cache DIR stats` as well as `kiln cache stats --cache DIR`.
  add_cache_locations(*cmd, args->cache.locations, "the cache folder (env KILN_CACHE), for the command that follows");
  CLI::App* stats = cmd->add_subcommand("stats", "print the cache's entries, files, bytes and hit rate");
  CLI::App* prune = cmd->add_subcommand(
      "prune", "remove least recently used entries until the cache fits, then every file no entry names");
  for (CLI::App* sub : {stats, prune}) {
    add_cache_locations(*sub, args->cache.locations,
                        "the cache folder (env KILN_CACHE); with an http[s]:// URL, stats also asks the server "
                        "whether it answers (and, from bazel-remote, what it holds); a URL alone has its first "
                        "level ($XDG_CACHE_HOME/kiln, else ~/.cache/kiln)");
    sub->add_flag("--json", args->json, "print the figures as one JSON object");
    if (sub != stats) continue;
    sub->add_option("--cache-timeout", args->cache.timeout, "the longest wait for a remote cache (as for kiln bake)");
    sub->add_option("--cache-ca", args->cache.ca, "the certificates an https:// cache is checked against");
  }
  prune->add_option("--max-size", args->max_size,
                    "the size to fit in, e.g. 2GiB; 0 empties it (default: KILN_CACHE_MAX_SIZE, else 10GiB)");
  auto folder = [args] {
    BakeOptions resolved;
    CacheRequest request = args->cache.request();
    request.with_bound = false;  // prune reads its own
    apply_cache(request, resolved);
    const std::filesystem::path dir = resolved.cache;
    if (dir.empty()) throw Error(ExitCode::BadUsage, "no cache named: give --cache DIR or set KILN_CACHE");
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec)) {
      // Named by the user, or the first level of the URL they gave (its default folder).
      const bool named = std::any_of(args->cache.locations.begin(), args->cache.locations.end(),
                                     [](const std::string& l) { return !l.empty() && !cache::is_url(l); });
      const std::string what =
          named || resolved.cache_remote.empty()
              ? concat("--cache ", dir.string())
              : concat("the first level of ", cache::redact_url(resolved.cache_remote), ", ", dir.string());
      throw Error(ExitCode::IoError, concat(what, ": no such folder (a bake with --cache makes it)"));
    }
    return dir;
  };
  // One set of figures: a JSON member, or a line (and the lookups' line).
  struct Part {
    std::string key;
    Json json;
    std::string text;
  };
  auto figures = [](const char* what, const cache::Stats& s, bool with_use) {
    const std::uint64_t lookups = s.hits + s.misses;
    Part p{what, {{"entries", s.entries}, {"files", s.files}, {"bytes", s.bytes}}, ""};
    if (with_use) {
      p.json["hits"] = s.hits;
      p.json["remote_hits"] = s.remote_hits;
      p.json["misses"] = s.misses;
      p.json["hit_rate"] = lookups ? Json(double(s.hits) / double(lookups)) : Json(nullptr);
    }
    p.text = concat(what, ": ", s.entries, s.entries == 1 ? " entry, " : " entries, ", s.files,
                    s.files == 1 ? " file, " : " files, ", human_bytes(double(s.bytes)), "\n");
    if (with_use)
      p.text +=
          concat("lookups: ", s.hits, s.hits == 1 ? " hit" : " hits",
                 s.remote_hits ? concat(" (", s.remote_hits, " from the remote level)") : "", ", ", s.misses,
                 s.misses == 1 ? " miss (hit rate " : " misses (hit rate ",
                 lookups ? concat(format_fixed(100.0 * double(s.hits) / double(lookups), 1), "%") : "none yet", ")\n");
    return p;
  };
  // The remote level's state: whether it answers, how fast, and what it holds where it says.
  auto remote_figures = [](const cache::RemoteStatus& r, const std::string& url) {
    Part p{"remote", {{"url", url}, {"answers", r.answers}}, ""};
    if (r.answers) p.json["ms"] = ms3(r.ms);
    if (!r.why.empty()) p.json["error"] = r.why;
    if (r.files) p.json["files"] = *r.files;
    if (r.bytes) p.json["bytes"] = *r.bytes, p.json["max_bytes"] = r.max_bytes.value_or(0);
    if (!r.answers) {
      p.text = concat("remote: ", url, ": ", r.why, "\n");
      return p;
    }
    p.text = concat("remote: ", url, ": answers (", format_fixed(r.ms, 1), " ms there and back)");
    if (r.bytes)
      p.text += concat("; holds ", r.files ? concat(*r.files, " files, ") : "", human_bytes(double(*r.bytes)), " of ",
                       human_bytes(double(r.max_bytes.value_or(0))));
    p.text += "\n";
    return p;
  };
  // --json: one object of the parts, on one line; else their lines.
  auto print = [args](const std::vector<Part>& parts) {
    Json j = Json::object();
    std::string text;
    for (const auto& p : parts) {
      if (!p.key.empty()) j[p.key] = p.json;
      text += p.text;
    }
    std::fputs(args->json ? (json_line(j) + "\n").c_str() : text.c_str(), stdout);
  };
  stats->callback([args, folder, figures, remote_figures, print, &action] {
    action = [args, folder, figures, remote_figures, print] {
      const Log quiet{.level = Verbosity::Quiet};
      BakeOptions resolved;
      CacheRequest request = args->cache.request();
      request.with_bound = false;
      apply_cache(request, resolved);
      cache::Store store(folder(), 0, quiet, resolved.cache_remote,
                         {.timeout = resolved.cache_timeout, .ca_file = resolved.cache_ca});
      std::vector<Part> parts = {figures("cache", store.stats(), true)};
      if (const auto remote = store.remote_status()) parts.push_back(remote_figures(*remote, store.remote()));
      print(parts);
      return 0;
    };
  });
  prune->callback([args, folder, figures, print, &action] {
    action = [args, folder, figures, print] {
      const std::uint64_t max = args->max_size.empty()  ? cache_max_bytes(args->cache.request())
                                : args->max_size == "0" ? 0
                                                        : parse_bytes("--max-size", args->max_size);
      const Log quiet{.level = Verbosity::Quiet};
      cache::Store store(folder(), max, quiet);
      const cache::Stats removed = store.prune(max);
      std::vector<Part> parts = {figures("removed", removed, false), figures("cache", store.stats(), true)};
      if (removed.failures == 0) {
        print(parts);
        return 0;
      }
      // Said in the one report (--json: one object), then exit 2.
      const std::string why = concat("--cache ", store.dir().string(), ": ", removed.failures,
                                     " file(s) could not be removed (permissions?)");
      parts.push_back({"error", why, ""});
      parts.push_back({"exit_code", 2, ""});
      print(parts);
      if (!args->json) std::fprintf(stderr, "kiln: error: %s\n", why.c_str());
      return static_cast<int>(ExitCode::IoError);
    };
  });
}

}  // namespace kiln::cli
