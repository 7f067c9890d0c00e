// Internal: validation of a JSON object against a plugin's parameter table.
// Shared by the style parser and the Python bindings (which hand dicts over
// as JSON), so both give the same messages.
#pragma once

#include "toonkit/params.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <set>
#include <string>
#include <vector>

namespace toonkit {

// Returns the validated Params (defaults filled in). Each problem is appended
// to `problems` as "<path>.<key>: <what is wrong>"; unknown keys are reported
// all at once, with a "did you mean" when one is close. A relative Path
// value is made absolute against `base_dir` (the style file's folder; empty:
// the working directory). `owner` names the plugin in the message for a
// table without parameters ("'flat' takes no parameters").
Params validate_params(const std::vector<ParamSpec>& specs, const nlohmann::json& object, const std::string& path,
                       std::vector<std::string>& problems, const std::set<std::string>& ignore_keys = {"plugin"},
                       const std::filesystem::path& base_dir = {}, const std::string& owner = {});

// A number as messages write it: the shortest of 6 significant digits (0.5, 1e+06).
std::string number_text(double v);

// "a", "b" and "c" -> "'a', 'b', 'c'".
std::string quoted_list(const std::vector<std::string>& words);

}  // namespace toonkit
