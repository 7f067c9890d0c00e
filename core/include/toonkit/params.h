// toonkit/params.h: typed plugin parameters, their schema, and validation.
//
// A plugin declares a ParamSpec per parameter (name, type, default, range or
// allowed values, one-line doc). The host validates a style's JSON object
// against the specs (unknown keys all reported at once with a "did you mean",
// wrong types, values out of range or not among the allowed ones), and hands
// the plugin a Params holding exactly one typed value per declared parameter.
// Plugins read them with the typed getters.
#pragma once

#include "toonkit/math.h"

#include <array>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <variant>
#include <vector>

namespace toonkit {

enum class ParamType {
    Bool,
    Int,
    Float,
    String,     // free text
    Enum,       // one of `choices`
    Color,      // [r, g, b], each in [min, max]
    FloatList,  // [x, ...]
    Ramp,       // [[index, shade], ...]: the paper's 1D ramp as steps
    Path,       // a file name; a relative one is resolved against the style file's folder
    IntChoice,  // an integer, one of `int_choices`
};
// Every type, in declaration order: the one list of them and of their names
// (`toonkit plugins`, the Python declarations and validation all use it).
const std::vector<ParamType>& param_types();
const char* to_string(ParamType type);
// The type named `name` ("float list"), or nothing.
std::optional<ParamType> param_type_named(const std::string& name);
// "bool, int, ... or int choice", for messages.
std::string param_type_names_text();

using RampSteps = std::vector<std::array<double, 2>>;
using ParamValue = std::variant<bool, int64_t, double, std::string, std::vector<double>, RampSteps>;

struct ParamSpec {
    std::string name;
    ParamType type = ParamType::Float;
    ParamValue default_value;
    std::string doc;
    // Numeric range (for Int, Float, and every element of Color, FloatList,
    // Ramp). min_exclusive turns [min, ...] into (min, ...].
    double min = -std::numeric_limits<double>::infinity();
    double max = std::numeric_limits<double>::infinity();
    bool min_exclusive = false;
    std::vector<std::string> choices;  // Enum
    std::vector<int64_t> int_choices;  // IntChoice
    bool required = false;             // no default: the style must give it
    // Float: the string "auto" is also accepted (the plugin sets the value
    // from the frame; Params::is_auto).
    bool allow_auto = false;
};

// Builders that read like a parameter table at the top of a plugin file.
ParamSpec param_bool(std::string name, bool def, std::string doc);
ParamSpec param_int(std::string name, int64_t def, int64_t lo, int64_t hi, std::string doc);
// Whether a range's lower end belongs to it: [lo, hi] or (lo, hi].
enum class LowerBound { Inclusive, Exclusive };
ParamSpec param_float(std::string name, double def, double lo, double hi, std::string doc,
                      LowerBound lower = LowerBound::Inclusive);
// A float that may also be "auto" (def: a number or "auto").
ParamSpec param_float_or_auto(std::string name, ParamValue def, double lo, double hi, std::string doc,
                              LowerBound lower = LowerBound::Inclusive);
ParamSpec param_string(std::string name, std::string def, std::string doc);
// A file the plugin reads. The style parser makes a relative path absolute,
// against the style file's folder (the working directory for a style that is
// not a file), so a style and its textures can move together.
ParamSpec param_path(std::string name, std::string def, std::string doc);
ParamSpec param_enum(std::string name, std::string def, std::vector<std::string> choices, std::string doc);
// An integer that is one of `choices` (a kernel size of 3 or 5), read with get_int.
ParamSpec param_int_choice(std::string name, int64_t def, std::vector<int64_t> choices, std::string doc);
ParamSpec param_color(std::string name, Vec3 def, std::string doc);
ParamSpec param_ramp(std::string name, RampSteps def, std::string doc);
ParamSpec param_float_list(std::string name, std::vector<double> def, double lo, double hi, std::string doc);

class Params {
public:
    Params() = default;
    void set(const std::string& name, ParamValue value) { m_values[name] = std::move(value); }
    bool has(const std::string& name) const { return m_values.count(name) != 0; }
    const std::map<std::string, ParamValue>& values() const { return m_values; }

    // Typed getters; a missing name or a wrong type throws toonkit::Error
    // (a plugin bug, never a user's).
    bool get_bool(const std::string& name) const;
    int64_t get_int(const std::string& name) const;
    double get_float(const std::string& name) const;  // also accepts an Int value
    // A float parameter declared with allow_auto that holds "auto".
    bool is_auto(const std::string& name) const;
    const std::string& get_string(const std::string& name) const;  // String, Enum and Path
    Vec3 get_color(const std::string& name) const;
    const std::vector<double>& get_float_list(const std::string& name) const;
    const RampSteps& get_ramp(const std::string& name) const;

private:
    std::map<std::string, ParamValue> m_values;
};

// Params holding every spec's default (required ones left out).
Params default_params(const std::vector<ParamSpec>& specs);

// Human-readable value, for `toonkit plugins` and messages.
std::string format_value(const ParamValue& value);

}  // namespace toonkit
