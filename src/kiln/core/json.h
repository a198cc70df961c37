#pragma once
// kiln's JSON: values built as nlohmann::json (which escapes and formats every scalar), laid out
// for people and line-oriented tools alike: json_lines() puts each member of the top object on a
// line of its own, and each element of a member that is an array of objects or arrays (a report's
// tasks, spherical-harmonic coefficients) on its own line; json_line() puts everything on one
// (--progress json's events, cache stats).
#include <nlohmann/json.hpp>

#include <string>

namespace kiln {

using Json = nlohmann::ordered_json;  // members in the order they are set

std::string json_lines(const Json& value);  // ends in a newline
std::string json_line(const Json& value);   // no newline

// Milliseconds as reports give them: rounded to the microsecond.
inline double ms3(double ms) { return double(static_cast<long long>(ms * 1000.0 + (ms < 0 ? -0.5 : 0.5))) / 1000.0; }

}  // namespace kiln
