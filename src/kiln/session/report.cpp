#include "kiln/session/report.h"

#include "kiln/core/text.h"

#include <nlohmann/json.hpp>

namespace kiln {

const EnumTable<TaskStatus>& task_statuses() {
  static const EnumTable<TaskStatus> table = {{"baked", TaskStatus::Baked},
                                              {"would bake", TaskStatus::WouldBake},
                                              {"skipped", TaskStatus::Skipped},
                                              {"failed", TaskStatus::Failed},
                                              {"not reached", TaskStatus::NotReached},
                                              {"from the cache", TaskStatus::FromCache},
                                              {"baked in memory", TaskStatus::InMemory},
                                              {"interrupted", TaskStatus::Interrupted}};
  return table;
}

namespace {
std::string json_list(const std::vector<std::string>& v);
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
    if (!t.cache.empty()) s += concat(", \"cache\": \"", t.cache, "\"");
    if (!t.cache_level.empty()) s += concat(", \"cache_level\": \"", t.cache_level, "\"");
    if (t.status == TaskStatus::Failed)
      s += concat(", \"error\": \"", json_escape(t.error), "\", \"exit_code\": ", t.exit_code);
    if (t.status == TaskStatus::Interrupted) s += concat(", \"error\": \"", json_escape(t.error), "\"");
    if (t.status == TaskStatus::Baked || t.status == TaskStatus::FromCache || t.status == TaskStatus::InMemory) {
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
  if (cached) s += concat(",\n  \"cache_warnings\": ", json_list(cache_warnings));
  if (!failed.empty()) s += concat(",\n  \"failed\": \"", json_escape(failed), "\"");
  if (interrupted) s += ",\n  \"interrupted\": true";
  return s + "\n}\n";
}

namespace {

std::string json_list(const std::vector<std::string>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += concat(i ? ", " : "", "\"", json_escape(v[i]), "\"");
  return s + "]";
}

}  // namespace

std::string plan_json(const std::vector<plan::PlannedTask>& tasks) {
  std::string s = "{\n  \"tasks\": [";
  for (std::size_t i = 0; i < tasks.size(); ++i) {
    const auto& t = tasks[i];
    s += concat(i ? "," : "", "\n    {\"name\": \"", json_escape(t.name), "\", \"kind\": \"", t.kind,
                "\", \"action\": \"", plan::actions().word(t.action), "\", \"reason\": \"", json_escape(t.reason),
                "\", \"hash\": \"", t.hash, "\", \"shard\": ", t.shard, ", \"inputs\": ", json_list(t.inputs),
                ", \"files\": ", json_list(t.files), ", \"outputs\": ", json_list(t.outputs),
                ", \"would_remove\": ", json_list(t.stale), "}");
  }
  return s + "\n  ]\n}\n";
}

namespace {

nlohmann::ordered_json errors_of(const Error& error) {
  const auto* many = dynamic_cast<const Errors*>(&error);
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const Error& e : many ? many->all() : std::vector<Error>{error}) {
    nlohmann::ordered_json one;
    if (e.located()) one = {{"file", e.pos().file}, {"line", e.pos().line}, {"column", e.pos().column}};
    one["message"] = e.message();
    one["exit_code"] = int(e.code());
    list.push_back(one);
  }
  return list;
}

}  // namespace

std::string error_json(const Error& error) {
  nlohmann::ordered_json j = {{"error", error.what()},
                              {"exit_code", int(error.code())},
                              {"tasks", nlohmann::ordered_json::array()},
                              {"errors", errors_of(error)}};
  return j.dump(2) + "\n";
}

std::string check_json(const std::string& job, const std::vector<plan::PlannedTask>& tasks, const Error* error,
                       const std::vector<std::string>& warnings) {
  nlohmann::ordered_json j = {{"job", job}, {"ok", error == nullptr}};
  j["exit_code"] = error ? int(error->code()) : 0;
  j["errors"] = error ? errors_of(*error) : nlohmann::ordered_json::array();
  j["warnings"] = warnings;
  j["tasks"] = nlohmann::ordered_json::parse(plan_json(tasks))["tasks"];
  return j.dump(2) + "\n";
}

std::string devices_json(const std::vector<gpu::DeviceInfo>& devices) {
  const gpu::DeviceInfo* best = gpu::preferred_device(devices);
  std::string s = "[";
  for (const auto& d : devices) {
    const auto& l = d.limits;
    s += concat(d.index ? "," : "", "\n  {\"index\": ", d.index, ", \"name\": \"", json_escape(d.name),
                "\", \"type\": \"", d.type, "\", \"driver\": \"", json_escape(d.driver), "\", \"api\": \"",
                d.api_version, "\", \"usable\": ", d.usable ? "true" : "false", ", \"why_unusable\": \"",
                json_escape(d.why_unusable), "\", \"default\": ", &d == best ? "true" : "false",
                ", \"max_storage_buffer_range\": ", l.max_storage_buffer_range,
                ", \"max_workgroup_invocations\": ", l.max_workgroup_invocations,
                ", \"max_push_constants\": ", l.max_push_constants,
                ", \"max_image_dimension_2d\": ", l.max_image_dimension_2d,
                ", \"device_local_heap\": ", l.device_local_heap,
                ", \"timestamps\": ", l.timestamp_period_ns > 0 ? "true" : "false", "}");
  }
  return s + "\n]\n";
}

}  // namespace kiln
