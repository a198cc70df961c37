// kiln cache stats | prune: the shared bake cache that --cache DIR (or KILN_CACHE) names.
#include <cstdio>
#include <memory>

#include "kiln/cache/store.h"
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
  CLI::App* stats = cmd->add_subcommand("stats", "print the cache's entries, files, bytes and hit rate");
  CLI::App* prune = cmd->add_subcommand(
      "prune", "remove least recently used entries until the cache fits, then every file no entry names");
  for (CLI::App* sub : {stats, prune}) {
    sub->add_option("--cache", args->cache.dir, "the cache folder (env KILN_CACHE)");
    sub->add_flag("--json", args->json, "print the figures as JSON");
  }
  prune->add_option("--max-size", args->max_size,
                    "the size to fit in, e.g. 2GiB; 0 empties it (default: --cache-max-size's, "
                    "KILN_CACHE_MAX_SIZE or 10GiB)");
  auto folder = [args] {
    BakeOptions resolved;
    apply_cache(args->cache.request(), resolved);
    const std::filesystem::path dir = resolved.cache;
    if (dir.empty()) throw Error(ExitCode::BadUsage, "no cache named: give --cache DIR or set KILN_CACHE");
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec))
      throw Error(ExitCode::IoError,
                  concat("--cache ", dir.string(), ": no such folder (a bake with --cache makes it)"));
    return dir;
  };
  auto print = [args](const char* what, const cache::Stats& s, bool with_use) {
    const std::uint64_t lookups = s.hits + s.misses;
    if (args->json) {
      std::printf("{\"%s\": {\"entries\": %llu, \"files\": %llu, \"bytes\": %llu", what, (unsigned long long)s.entries,
                  (unsigned long long)s.files, (unsigned long long)s.bytes);
      if (with_use)
        std::printf(", \"hits\": %llu, \"misses\": %llu, \"hit_rate\": %s", (unsigned long long)s.hits,
                    (unsigned long long)s.misses, lookups ? format_fixed(double(s.hits) / lookups, 4).c_str() : "null");
      std::printf("}}\n");
      return;
    }
    std::printf("%s: %llu entries, %llu files, %s\n", what, (unsigned long long)s.entries, (unsigned long long)s.files,
                human_bytes(double(s.bytes)).c_str());
    if (with_use)
      std::printf("lookups: %llu hits, %llu misses (hit rate %s)\n", (unsigned long long)s.hits,
                  (unsigned long long)s.misses,
                  lookups ? concat(format_fixed(100.0 * double(s.hits) / lookups, 1), "%").c_str() : "none yet");
  };
  stats->callback([args, folder, print, &action] {
    action = [args, folder, print] {
      const Log quiet{.level = Verbosity::Quiet};
      print("cache", cache::Store(folder(), 0, quiet).stats(), true);
      return 0;
    };
  });
  prune->callback([args, folder, print, &action] {
    action = [args, folder, print] {
      const std::uint64_t max = args->max_size.empty()  ? cache_max_bytes(args->cache.request())
                                : args->max_size == "0" ? 0
                                                        : parse_bytes("--max-size", args->max_size);
      const Log quiet{.level = Verbosity::Quiet};
      cache::Store store(folder(), max, quiet);
      print("removed", store.prune(max), false);
      print("cache", store.stats(), true);
      return 0;
    };
  });
}

}  // namespace kiln::cli
