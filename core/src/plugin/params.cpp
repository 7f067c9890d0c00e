// Typed plugin parameters: builders, getters, defaults, formatting.
// Validation of a style's JSON against the specs lives in param_validation.cpp.
#include "toonkit/params.h"

#include "toonkit/error.h"

#include <iterator>
#include <sstream>

namespace toonkit {

namespace {

constexpr std::pair<ParamType, const char*> kParamTypeNames[] = {
    {ParamType::Bool, "bool"},       {ParamType::Int, "int"},
    {ParamType::Float, "float"},     {ParamType::String, "string"},
    {ParamType::Enum, "enum"},       {ParamType::Color, "color"},
    {ParamType::FloatList, "float list"}, {ParamType::Ramp, "ramp"},
    {ParamType::Path, "path"},       {ParamType::IntChoice, "int choice"},
};

}  // namespace

const std::vector<ParamType>& param_types() {
    static const std::vector<ParamType> types = [] {
        std::vector<ParamType> out;
        for (const auto& [type, name] : kParamTypeNames) out.push_back(type);
        return out;
    }();
    return types;
}

const char* to_string(ParamType type) {
    for (const auto& [t, name] : kParamTypeNames)
        if (t == type) return name;
    return "?";
}

std::optional<ParamType> param_type_named(const std::string& name) {
    for (const auto& [type, n] : kParamTypeNames)
        if (name == n) return type;
    return std::nullopt;
}

std::string param_type_names_text() {
    std::string out;
    const size_t count = std::size(kParamTypeNames);
    for (size_t i = 0; i < count; ++i)
        out += std::string(i == 0 ? "" : (i + 1 == count ? " or " : ", ")) + kParamTypeNames[i].second;
    return out;
}

namespace {

// The fields every kind of parameter has; the param_* below add their bounds.
ParamSpec spec(std::string name, ParamType type, ParamValue def, std::string doc) {
    ParamSpec s;
    s.name = std::move(name);
    s.type = type;
    s.default_value = std::move(def);
    s.doc = std::move(doc);
    return s;
}

}  // namespace

ParamSpec param_bool(std::string name, bool def, std::string doc) {
    return spec(std::move(name), ParamType::Bool, def, std::move(doc));
}

ParamSpec param_int(std::string name, int64_t def, int64_t lo, int64_t hi, std::string doc) {
    ParamSpec s = spec(std::move(name), ParamType::Int, def, std::move(doc));
    s.min = double(lo);
    s.max = double(hi);
    return s;
}

ParamSpec param_float(std::string name, double def, double lo, double hi, std::string doc, LowerBound lower) {
    ParamSpec s = spec(std::move(name), ParamType::Float, def, std::move(doc));
    s.min = lo;
    s.max = hi;
    s.min_exclusive = lower == LowerBound::Exclusive;
    return s;
}

ParamSpec param_float_or_auto(std::string name, ParamValue def, double lo, double hi, std::string doc,
                              LowerBound lower) {
    ParamSpec s = spec(std::move(name), ParamType::Float, std::move(def), std::move(doc));
    s.min = lo;
    s.max = hi;
    s.min_exclusive = lower == LowerBound::Exclusive;
    s.allow_auto = true;
    return s;
}

ParamSpec param_string(std::string name, std::string def, std::string doc) {
    return spec(std::move(name), ParamType::String, std::move(def), std::move(doc));
}

ParamSpec param_path(std::string name, std::string def, std::string doc) {
    return spec(std::move(name), ParamType::Path, std::move(def), std::move(doc));
}

ParamSpec param_enum(std::string name, std::string def, std::vector<std::string> choices, std::string doc) {
    ParamSpec s = spec(std::move(name), ParamType::Enum, std::move(def), std::move(doc));
    s.choices = std::move(choices);
    return s;
}

ParamSpec param_int_choice(std::string name, int64_t def, std::vector<int64_t> choices, std::string doc) {
    ParamSpec s = spec(std::move(name), ParamType::IntChoice, def, std::move(doc));
    s.int_choices = std::move(choices);
    return s;
}

ParamSpec param_color(std::string name, Vec3 def, std::string doc) {
    ParamSpec s = spec(std::move(name), ParamType::Color, std::vector<double>{def.x, def.y, def.z}, std::move(doc));
    s.min = 0.0;
    return s;
}

ParamSpec param_ramp(std::string name, RampSteps def, std::string doc) {
    ParamSpec s = spec(std::move(name), ParamType::Ramp, std::move(def), std::move(doc));
    s.min = 0.0;
    return s;
}

ParamSpec param_float_list(std::string name, std::vector<double> def, double lo, double hi, std::string doc) {
    ParamSpec s = spec(std::move(name), ParamType::FloatList, std::move(def), std::move(doc));
    s.min = lo;
    s.max = hi;
    return s;
}

namespace {

template <typename T>
const T& typed(const std::map<std::string, ParamValue>& values, const std::string& name, const char* wanted) {
    auto it = values.find(name);
    if (it == values.end()) throw Error("parameter '" + name + "' was not declared or has no value");
    if (const T* v = std::get_if<T>(&it->second)) return *v;
    throw Error("parameter '" + name + "' is not of type " + wanted);
}

}  // namespace

bool Params::get_bool(const std::string& name) const { return typed<bool>(m_values, name, "bool"); }
int64_t Params::get_int(const std::string& name) const { return typed<int64_t>(m_values, name, "int"); }
double Params::get_float(const std::string& name) const {
    auto it = m_values.find(name);
    if (it != m_values.end())
        if (const int64_t* i = std::get_if<int64_t>(&it->second)) return double(*i);
    return typed<double>(m_values, name, "float");
}
bool Params::is_auto(const std::string& name) const {
    auto it = m_values.find(name);
    if (it == m_values.end()) throw Error("parameter '" + name + "' is missing");
    const std::string* text = std::get_if<std::string>(&it->second);
    return text && *text == "auto";
}
const std::string& Params::get_string(const std::string& name) const {
    return typed<std::string>(m_values, name, "string");
}
Vec3 Params::get_color(const std::string& name) const {
    const auto& c = typed<std::vector<double>>(m_values, name, "color");
    if (c.size() != 3) throw Error("parameter '" + name + "' is not a colour of 3 values");
    return Vec3(float(c[0]), float(c[1]), float(c[2]));
}
const std::vector<double>& Params::get_float_list(const std::string& name) const {
    return typed<std::vector<double>>(m_values, name, "float list");
}
const RampSteps& Params::get_ramp(const std::string& name) const {
    return typed<RampSteps>(m_values, name, "ramp");
}

Params default_params(const std::vector<ParamSpec>& specs) {
    Params p;
    for (const auto& s : specs)
        if (!s.required) p.set(s.name, s.default_value);
    return p;
}

std::string format_value(const ParamValue& value) {
    std::ostringstream out;
    std::visit(
        [&](const auto& v) {
            using T = std::decay_t<decltype(v)>;
            if constexpr (std::is_same_v<T, bool>) {
                out << (v ? "true" : "false");
            } else if constexpr (std::is_same_v<T, int64_t> || std::is_same_v<T, double>) {
                out << v;
            } else if constexpr (std::is_same_v<T, std::string>) {
                out << '"' << v << '"';
            } else if constexpr (std::is_same_v<T, std::vector<double>>) {
                out << '[';
                for (size_t i = 0; i < v.size(); ++i) out << (i ? ", " : "") << v[i];
                out << ']';
            } else {
                out << '[';
                for (size_t i = 0; i < v.size(); ++i) out << (i ? ", " : "") << '[' << v[i][0] << ", " << v[i][1] << ']';
                out << ']';
            }
        },
        value);
    return out.str();
}

}  // namespace toonkit
