#include "kiln/session/report.h"

#include <regex>

#include "kiln/core/json.h"
#include "kiln/core/text.h"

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

Json files_of(const std::vector<OutputReport>& outputs) {
  Json list = Json::array();
  for (const auto& o : outputs) list.push_back({{"path", o.path}, {"bytes", o.bytes}});
  return list;
}

Json errors_of(const Error& error) {
  const auto* many = dynamic_cast<const Errors*>(&error);
  Json list = Json::array();
  for (const Error& e : many ? many->all() : std::vector<Error>{error}) {
    Json one;
    if (e.located()) one = {{"file", e.pos().file}, {"line", e.pos().line}, {"column", e.pos().column}};
    one["message"] = e.message();
    one["exit_code"] = int(e.code());
    list.push_back(one);
  }
  return list;
}

// A warning as errors_of gives an error: where it says "FILE:LINE:COLUMN: " first, that place.
Json warnings_of(const std::vector<std::string>& warnings) {
  static const std::regex located(R"(^(.+?):([0-9]+):([0-9]+): ([\s\S]*)$)");
  Json list = Json::array();
  for (const std::string& w : warnings) {
    std::smatch m;
    if (std::regex_match(w, m, located))
      list.push_back({{"file", m[1].str()},
                      {"line", std::stoi(m[2].str())},
                      {"column", std::stoi(m[3].str())},
                      {"message", m[4].str()}});
    else
      list.push_back({{"message", w}});
  }
  return list;
}

Json plan_tasks_of(const std::vector<plan::PlannedTask>& tasks) {
  Json list = Json::array();
  for (const auto& t : tasks)
    list.push_back({{"name", t.name},
                    {"kind", t.kind},
                    {"action", plan::actions().word(t.action)},
                    {"reason", t.reason},
                    {"hash", t.hash},
                    {"shard", t.shard},
                    {"inputs", t.inputs},
                    {"files", t.files},
                    {"outputs", t.outputs},
                    {"would_remove", t.stale}});
  return list;
}

}  // namespace

std::string BakeReport::to_json() const {
  Json j = {{"device", device},
            {"dry_run", dry_run},
            {"wall_ms", ms3(wall_ms)},
            {"gpu_ms", ms3(gpu_ms)},
            {"encode_wait_ms", ms3(encode_wait_ms)},
            {"tasks", Json::array()}};
  for (const auto& t : tasks) {
    Json task = {{"name", t.name},
                 {"kind", t.kind},
                 {"status", task_statuses().word(t.status)},
                 {"action", plan::actions().word(t.action)},
                 {"reason", t.reason}};
    if (!t.cache.empty()) task["cache"] = t.cache;
    if (!t.cache_level.empty()) task["cache_level"] = t.cache_level;
    if (t.status == TaskStatus::Failed || t.status == TaskStatus::Interrupted) task["error"] = t.error;
    if (t.status == TaskStatus::Failed) task["exit_code"] = t.exit_code;
    if (t.status == TaskStatus::Baked || t.status == TaskStatus::FromCache || t.status == TaskStatus::InMemory) {
      task["wall_ms"] = ms3(t.wall_ms);
      task["gpu_ms"] = ms3(t.gpu_ms);
      task["compute_ms"] = ms3(t.compute_ms);
      task["encode_ms"] = ms3(t.encode_ms);
      task["wait_ms"] = ms3(t.wait_ms);
    }
    task["outputs"] = files_of(t.outputs);
    if (!t.removed.empty()) task[dry_run ? "would_remove" : "removed"] = t.removed;
    j["tasks"].push_back(task);
  }
  j["previews"] = files_of(previews);
  if (cached) j["cache_warnings"] = cache_warnings;
  if (!failed.empty()) {  // the failure at the top as well, where an error before baking has it
    j["failed"] = failed;
    for (const auto& t : tasks)
      if (t.name == failed && t.status == TaskStatus::Failed) {
        j["error"] = t.error;
        j["exit_code"] = t.exit_code;
      }
  }
  if (interrupted) j["interrupted"] = true;
  return json_lines(j);
}

std::string plan_json(const std::vector<plan::PlannedTask>& tasks) {
  return json_lines(Json{{"tasks", plan_tasks_of(tasks)}});
}

std::string error_json(const Error& error) {
  return json_lines(Json{{"error", error.what()},
                         {"exit_code", int(error.code())},
                         {"tasks", Json::array()},
                         {"errors", errors_of(error)}});
}

std::string check_json(const std::string& job, const std::vector<plan::PlannedTask>& tasks, const Error* error,
                       const std::vector<std::string>& warnings) {
  return json_lines(Json{{"job", job},
                         {"ok", error == nullptr},
                         {"exit_code", error ? int(error->code()) : 0},
                         {"errors", error ? errors_of(*error) : Json::array()},
                         {"warnings", warnings_of(warnings)},
                         {"tasks", plan_tasks_of(tasks)}});
}

std::string devices_json(const std::vector<gpu::DeviceInfo>& devices) {
  const gpu::DeviceInfo* best = gpu::preferred_device(devices);
  Json list = Json::array();
  for (const auto& d : devices) {
    const auto& l = d.limits;
    list.push_back({{"index", d.index},
                    {"name", d.name},
                    {"type", d.type},
                    {"driver", d.driver},
                    {"api", d.api_version},
                    {"usable", d.usable},
                    {"why_unusable", d.why_unusable},
                    {"default", &d == best},
                    {"max_storage_buffer_range", l.max_storage_buffer_range},
                    {"max_workgroup_invocations", l.max_workgroup_invocations},
                    {"max_push_constants", l.max_push_constants},
                    {"max_image_dimension_2d", l.max_image_dimension_2d},
                    {"device_local_heap", l.device_local_heap},
                    {"timestamps", l.timestamp_period_ns > 0}});
  }
  return json_lines(list);
}

}  // namespace kiln
