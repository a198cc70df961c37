#include "kiln/session/report.h"

#include "kiln/core/text.h"

namespace kiln {

const EnumTable<TaskStatus>& task_statuses() {
  static const EnumTable<TaskStatus> table = {{"baked", TaskStatus::Baked},
                                              {"would bake", TaskStatus::WouldBake},
                                              {"skipped", TaskStatus::Skipped},
                                              {"failed", TaskStatus::Failed},
                                              {"not reached", TaskStatus::NotReached}};
  return table;
}

std::string BakeReport::to_json() const {
  std::string s = concat("{\n  \"device\": \"", json_escape(device), "\",\n  \"dry_run\": ", dry_run ? "true" : "false",
                         ",\n  \"wall_ms\": ", format_fixed(wall_ms), ",\n  \"gpu_ms\": ", format_fixed(gpu_ms),
                         ",\n  \"encode_wait_ms\": ", format_fixed(encode_wait_ms), ",\n  \"tasks\": [");
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    const auto& t = tasks[i];
    s += concat(i ? "," : "", "\n    {\"name\": \"", json_escape(t.name), "\", \"kind\": \"", t.kind,
                "\", \"status\": \"", task_statuses().word(t.status), "\", \"action\": \"",
                plan::actions().word(t.action), "\", \"reason\": \"", json_escape(t.reason), "\"");
    if (t.status == TaskStatus::Failed)
      s += concat(", \"error\": \"", json_escape(t.error), "\", \"exit_code\": ", t.exit_code);
    if (t.status == TaskStatus::Baked) {
      s += concat(", \"wall_ms\": ", format_fixed(t.wall_ms), ", \"gpu_ms\": ", format_fixed(t.gpu_ms),
                  ", \"compute_ms\": ", format_fixed(t.compute_ms), ", \"encode_ms\": ", format_fixed(t.encode_ms),
                  ", \"wait_ms\": ", format_fixed(t.wait_ms));
    }
    s += ", \"outputs\": [";
    for (std::size_t o = 0; o < t.outputs.size(); ++o)
      s += concat(o ? ", " : "", "{\"path\": \"", json_escape(t.outputs[o].path), "\", \"bytes\": ", t.outputs[o].bytes,
                  "}");
    s += "]";
    if (!t.removed.empty()) {
      s += concat(", \"", dry_run ? "would_remove" : "removed", "\": [");
      for (std::size_t r = 0; r < t.removed.size(); ++r)
        s += concat(r ? ", " : "", "\"", json_escape(t.removed[r]), "\"");
      s += "]";
    }
    s += "}";
  }
  s += "\n  ],\n  \"previews\": [";
  for (std::size_t o = 0; o < previews.size(); ++o)
    s += concat(o ? ", " : "", "{\"path\": \"", json_escape(previews[o].path), "\", \"bytes\": ", previews[o].bytes,
                "}");
  s += "]";
  if (!failed.empty()) s += concat(",\n  \"failed\": \"", json_escape(failed), "\"");
  return s + "\n}\n";
}

}  // namespace kiln
