// Validation of plugin parameters given as JSON (style files, Python dicts).
#include "plugin/param_validation.h"

#include "toonkit/registry.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace toonkit {

using nlohmann::json;

std::string number_text(double v) {
    std::ostringstream out;
    out << v;
    return out.str();
}

std::string quoted_list(const std::vector<std::string>& words) {
    std::string out;
    for (size_t i = 0; i < words.size(); ++i) out += (i ? ", '" : "'") + words[i] + "'";
    return out;
}

namespace {

std::string json_type_name(const json& v) {
    if (v.is_boolean()) return "a boolean";
    if (v.is_number_integer() || v.is_number_unsigned()) return "an integer";
    if (v.is_number()) return "a number";
    if (v.is_string()) return "a string";
    if (v.is_array()) return "an array";
    if (v.is_object()) return "an object";
    return "null";
}

std::string range_text(const ParamSpec& s) {
    std::ostringstream out;
    out << (s.min_exclusive ? "(" : "[") << s.min << ", " << s.max << "]";
    return out.str();
}

bool in_range(const ParamSpec& s, double v) {
    if (!std::isfinite(v)) return false;
    if (s.min_exclusive ? !(v > s.min) : !(v >= s.min)) return false;
    return v <= s.max;
}


// Reads one number of a value, checking range; `where` names it in messages.
bool read_number(const ParamSpec& s, const json& v, const std::string& where, std::vector<std::string>& problems,
                 double& out) {
    if (!v.is_number()) {
        problems.push_back(where + ": expected a number, got " + json_type_name(v));
        return false;
    }
    out = v.get<double>();
    if (!in_range(s, out)) {
        problems.push_back(where + ": " + number_text(out) + " is out of range " + range_text(s));
        return false;
    }
    return true;
}

}  // namespace

Params validate_params(const std::vector<ParamSpec>& specs, const json& object, const std::string& path,
                       std::vector<std::string>& problems, const std::set<std::string>& ignore_keys,
                       const std::filesystem::path& base_dir, const std::string& owner) {
    Params params = default_params(specs);
    if (!object.is_object()) {
        problems.push_back(path + ": expected an object, got " + json_type_name(object));
        return params;
    }
    std::vector<std::string> names;  // top-level keys: "specular.power" shows as "specular"
    for (const auto& s : specs) {
        std::string top = s.name.substr(0, s.name.find('.'));
        if (std::find(names.begin(), names.end(), top) == names.end()) names.push_back(top);
    }

    std::vector<std::string> unknown;
    for (auto it = object.begin(); it != object.end(); ++it) {
        const std::string& key = it.key();
        if (ignore_keys.count(key)) continue;
        const ParamSpec* spec = nullptr;
        for (const auto& s : specs)
            if (s.name == key) spec = &s;
        const json& v = it.value();
        const bool is_group = v.is_object() && std::any_of(specs.begin(), specs.end(), [&](const ParamSpec& s) {
                                  return s.name.rfind(key + ".", 0) == 0;
                              });
        if (is_group) {
            // Validate the group's keys against the "<group>.<key>" specs,
            // then move the values back under their dotted names.
            std::vector<ParamSpec> inner;
            for (const auto& s : specs)
                if (s.name.rfind(key + ".", 0) == 0) {
                    inner.push_back(s);
                    inner.back().name = s.name.substr(key.size() + 1);
                }
            Params group = validate_params(inner, v, path + "." + key, problems, {}, base_dir, owner);
            for (const auto& [name, value] : group.values()) params.set(key + "." + name, value);
            if (spec && spec->type == ParamType::Bool) params.set(key, true);
            continue;
        }
        if (!spec) {
            unknown.push_back(key);
            continue;
        }
        const std::string where = path + "." + key;
        switch (spec->type) {
            case ParamType::Bool:
                if (v.is_boolean()) params.set(key, v.get<bool>());
                else problems.push_back(where + ": expected true or false, got " + json_type_name(v));
                break;
            case ParamType::Int: {
                if (!v.is_number_integer() && !(v.is_number_float() && std::floor(v.get<double>()) == v.get<double>())) {
                    problems.push_back(where + ": expected an integer, got " + json_type_name(v));
                    break;
                }
                double d;
                if (!read_number(*spec, v, where, problems, d)) break;
                // An integer parameter declared without bounds (from Python)
                // takes any number the range check lets through: converting
                // one past int64_t would be undefined behaviour.
                if (!(d >= -0x1p63 && d < 0x1p63)) {
                    problems.push_back(where + ": " + number_text(d) +
                                       " is beyond the integers toonkit holds (-2^63 to 2^63 - 1)");
                    break;
                }
                params.set(key, int64_t(d));
                break;
            }
            case ParamType::IntChoice: {
                std::string allowed;
                for (size_t i = 0; i < spec->int_choices.size(); ++i)
                    allowed += (i ? ", " : "") + std::to_string(spec->int_choices[i]);
                if (!v.is_number_integer()) {
                    problems.push_back(where + ": expected one of " + allowed + ", got " + json_type_name(v));
                    break;
                }
                const int64_t value = v.get<int64_t>();
                if (std::find(spec->int_choices.begin(), spec->int_choices.end(), value) == spec->int_choices.end())
                    problems.push_back(where + ": " + std::to_string(value) + " is not one of " + allowed);
                else
                    params.set(key, value);
                break;
            }
            case ParamType::Float: {
                if (spec->allow_auto && v.is_string()) {
                    if (v.get<std::string>() == "auto")
                        params.set(key, std::string("auto"));
                    else
                        problems.push_back(where + ": expected a number or \"auto\", got \"" + v.get<std::string>() +
                                           "\"");
                    break;
                }
                double d;
                if (read_number(*spec, v, where, problems, d)) params.set(key, d);
                break;
            }
            case ParamType::String:
                if (v.is_string()) params.set(key, v.get<std::string>());
                else problems.push_back(where + ": expected a string, got " + json_type_name(v));
                break;
            case ParamType::Path:
                if (!v.is_string()) {
                    problems.push_back(where + ": expected a file name (a string), got " + json_type_name(v));
                } else if (v.get<std::string>().empty()) {
                    params.set(key, std::string());  // unset: the plugin's default behaviour
                } else {
                    std::error_code ec;
                    const std::filesystem::path given = v.get<std::string>();
                    const std::filesystem::path resolved = std::filesystem::absolute(
                        given.is_relative() && !base_dir.empty() ? base_dir / given : given, ec);
                    params.set(key, (ec ? given : resolved.lexically_normal()).string());
                }
                break;
            case ParamType::Enum: {
                if (!v.is_string()) {
                    problems.push_back(where + ": expected one of " + quoted_list(spec->choices) + ", got " +
                                       json_type_name(v));
                    break;
                }
                const std::string value = v.get<std::string>();
                bool ok = false;
                for (const auto& c : spec->choices) ok = ok || c == value;
                if (ok) {
                    params.set(key, value);
                } else {
                    std::string msg = where + ": '" + value + "' is not one of " + quoted_list(spec->choices);
                    auto close = close_matches(value, spec->choices);
                    if (!close.empty()) msg += " (did you mean '" + close.front() + "'?)";
                    problems.push_back(msg);
                }
                break;
            }
            case ParamType::Color:
            case ParamType::FloatList: {
                const bool color = spec->type == ParamType::Color;
                if (!v.is_array() || (color && v.size() != 3)) {
                    problems.push_back(where + ": expected " +
                                       (color ? std::string("[r, g, b]") : std::string("an array of numbers")) +
                                       ", got " + json_type_name(v) +
                                       (v.is_array() ? " of " + std::to_string(v.size()) : std::string()));
                    break;
                }
                std::vector<double> values;
                bool ok = true;
                for (size_t i = 0; i < v.size(); ++i) {
                    double d;
                    ok = read_number(*spec, v[i], where + "[" + std::to_string(i) + "]", problems, d) && ok;
                    values.push_back(d);
                }
                if (ok) params.set(key, values);
                break;
            }
            case ParamType::Ramp: {
                if (!v.is_array() || v.empty()) {
                    problems.push_back(where + ": expected a non-empty array of [index, shade] steps, got " +
                                       (v.is_array() ? std::string("an empty array") : json_type_name(v)));
                    break;
                }
                RampSteps steps;
                bool ok = true;
                for (size_t i = 0; i < v.size(); ++i) {
                    const std::string at = where + "[" + std::to_string(i) + "]";
                    if (!v[i].is_array() || v[i].size() != 2) {
                        problems.push_back(at + ": expected [index, shade], got " + json_type_name(v[i]));
                        ok = false;
                        continue;
                    }
                    ParamSpec unit = *spec;
                    unit.min = 0.0;
                    unit.max = 1.0;
                    unit.min_exclusive = false;
                    double index, shade;
                    bool good = read_number(unit, v[i][0], at + "[0]", problems, index);
                    good = read_number(*spec, v[i][1], at + "[1]", problems, shade) && good;
                    if (good && !steps.empty() && index <= steps.back()[0]) {
                        problems.push_back(at + "[0]: step index " + number_text(index) +
                                           " must be greater than the previous step's " +
                                           number_text(steps.back()[0]) + " (steps in increasing order)");
                        good = false;
                    }
                    ok = ok && good;
                    steps.push_back({index, shade});
                }
                if (ok) params.set(key, steps);
                break;
            }
        }
    }
    if (!unknown.empty()) {
        std::string msg = path + ": unknown key" + (unknown.size() > 1 ? "s " : " ");
        for (size_t i = 0; i < unknown.size(); ++i) {
            msg += (i ? ", '" : "'") + unknown[i] + "'";
            auto close = close_matches(unknown[i], names);
            if (!close.empty()) msg += " (did you mean '" + close.front() + "'?)";
        }
        if (names.empty())
            msg += "; " + (owner.empty() ? std::string("it") : "'" + owner + "'") + " takes no parameters";
        else
            msg += "; known: " + quoted_list(names);
        problems.push_back(msg);
    }
    for (const auto& s : specs)
        if (s.required && !object.contains(s.name)) problems.push_back(path + "." + s.name + ": required, missing");
    return params;
}

}  // namespace toonkit
