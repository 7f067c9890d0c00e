// The style file: parsing and key-by-key validation against plugin schemas.
#include "toonkit/style.h"

#include "plugin/param_validation.h"
#include "toonkit/error.h"
#include "toonkit/registry.h"
#include "toonkit/stroke_builder.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <optional>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace toonkit {

using nlohmann::json;

namespace {

std::string a_kind(PluginKind kind) { return kind == PluginKind::Shader ? "a shader" : "an edge"; }

const std::vector<std::string> kTopKeys{"shader", "edges", "lines", "background"};
const std::vector<std::string> kLineKeys{"color",      "width",        "width_unit", "antialias", "simplify",
                                         "name",       "select",       "alpha",      "caps",      "join",
                                         "chain",      "split_angle",  "split_length", "min_length", "dashes",
                                         "sampling",   "modifiers"};
const std::vector<std::string> kSelectKeys{"edge_types", "visibility", "objects", "materials"};
const std::vector<std::string> kModifierKeys{"type", "by", "range", "curve", "colors", "blend", "influence", "name"};

void report_unknown(const json& object, const std::vector<std::string>& known, const std::string& path,
                    std::vector<std::string>& problems) {
    std::vector<std::string> unknown;
    for (auto it = object.begin(); it != object.end(); ++it) {
        bool ok = false;
        for (const auto& k : known) ok = ok || k == it.key();
        if (!ok) unknown.push_back(it.key());
    }
    if (unknown.empty()) return;
    std::string msg = (path.empty() ? std::string("top level") : path) + ": unknown key" +
                      (unknown.size() > 1 ? "s " : " ");
    for (size_t i = 0; i < unknown.size(); ++i) {
        msg += (i ? ", '" : "'") + unknown[i] + "'";
        auto close = close_matches(unknown[i], known);
        if (!close.empty()) msg += " (did you mean '" + close.front() + "'?)";
    }
    msg += "; known: " + quoted_list(known);
    problems.push_back(msg);
}

bool read_color(const json& v, size_t n, const std::string& path, std::vector<std::string>& problems, float* out) {
    if (!v.is_array() || v.size() != n) {
        problems.push_back(path + ": expected an array of " + std::to_string(n) + " numbers");
        return false;
    }
    for (size_t i = 0; i < n; ++i) {
        if (!v[i].is_number() || !(v[i].get<double>() >= 0.0) || v[i].get<double>() > 1.0) {
            problems.push_back(path + "[" + std::to_string(i) + "]: expected a number in [0, 1]");
            return false;
        }
        out[i] = v[i].get<float>();
    }
    return true;
}

PluginUse parse_plugin_use(const json& v, const std::string& path, PluginKind kind, Registry& registry,
                           const std::string& base_dir, std::vector<std::string>& problems) {
    PluginUse use;
    use.path = path;
    if (!v.is_object()) {
        problems.push_back(path + ": expected an object with a \"plugin\" key");
        return use;
    }
    if (!v.contains("plugin") || !v["plugin"].is_string()) {
        problems.push_back(path + ".plugin: missing (the name of " + a_kind(kind) + " plugin)");
        return use;
    }
    use.plugin = v["plugin"].get<std::string>();
    const PluginHandle* handle = nullptr;
    try {
        handle = &registry.get(use.plugin, path + ".plugin", kind);
    } catch (const Error& e) {
        problems.push_back(e.what());
        return use;
    }
    if (handle->info().kind != kind) {
        problems.push_back(path + ".plugin: '" + use.plugin + "' is " + a_kind(handle->info().kind) +
                           " plugin, expected " + a_kind(kind) + " plugin");
        return use;
    }
    use.params = validate_params(handle->info().params, v, path, problems, {"plugin"}, base_dir, use.plugin);
    return use;
}

// A number in [lo, hi] (or (lo, hi] when `open_low`), else a problem.
bool read_number(const json& v, double lo, double hi, bool open_low, const std::string& path, const char* unit,
                 std::vector<std::string>& problems, float& out) {
    if (v.is_number() && std::isfinite(v.get<double>()) && (open_low ? v.get<double>() > lo : v.get<double>() >= lo) &&
        v.get<double>() <= hi) {
        out = v.get<float>();
        return true;
    }
    char range[96];
    std::snprintf(range, sizeof range, "%s%g, %g]%s%s", open_low ? "(" : "[", lo, hi, *unit ? " " : "", unit);
    problems.push_back(path + ": expected a number in " + range);
    return false;
}

bool read_strings(const json& v, const std::string& path, std::vector<std::string>& problems,
                  std::vector<std::string>& out) {
    if (!v.is_array() || !std::all_of(v.begin(), v.end(), [](const json& e) { return e.is_string(); })) {
        problems.push_back(path + ": expected an array of strings");
        return false;
    }
    for (const json& e : v) out.push_back(e.get<std::string>());
    return true;
}

template <typename E>
bool read_choice(const json& v, const std::vector<std::pair<const char*, E>>& choices, const std::string& path,
                 std::vector<std::string>& problems, E& out) {
    std::vector<std::string> names;
    for (const auto& [name, value] : choices) {
        names.push_back(name);
        if (v.is_string() && v.get<std::string>() == name) {
            out = value;
            return true;
        }
    }
    std::string msg = path + ": expected one of " + quoted_list(names);
    if (v.is_string()) {
        msg = path + ": '" + v.get<std::string>() + "' is not one of " + quoted_list(names);
        const auto close = close_matches(v.get<std::string>(), names);
        if (!close.empty()) msg += " (did you mean '" + close.front() + "'?)";
    }
    problems.push_back(msg);
    return false;
}

const std::vector<std::pair<const char*, StrokeModifier::Channel>> kChannels{
    {"thickness", StrokeModifier::Channel::Thickness},
    {"color", StrokeModifier::Channel::Color},
    {"alpha", StrokeModifier::Channel::Alpha},
    {"function", StrokeModifier::Channel::Function}};
const std::vector<std::pair<const char*, StrokeModifier::Input>> kInputs{
    {"along", StrokeModifier::Input::Along},
    {"distance", StrokeModifier::Input::Distance},
    {"crease_angle", StrokeModifier::Input::CreaseAngle},
    {"curvature", StrokeModifier::Input::Curvature},
    {"material", StrokeModifier::Input::Material}};
const std::vector<std::pair<const char*, StrokeModifier::Blend>> kBlends{
    {"multiply", StrokeModifier::Blend::Multiply},
    {"replace", StrokeModifier::Blend::Replace},
    {"add", StrokeModifier::Blend::Add}};
const std::vector<std::pair<const char*, StrokeCap>> kCaps{
    {"butt", StrokeCap::Butt}, {"round", StrokeCap::Round}, {"square", StrokeCap::Square}};
const std::vector<std::pair<const char*, StrokeJoin>> kJoins{
    {"round", StrokeJoin::Round}, {"bevel", StrokeJoin::Bevel}, {"miter", StrokeJoin::Miter}};

template <typename E>
const char* choice_name(const std::vector<std::pair<const char*, E>>& choices, E value) {
    for (const auto& [name, v] : choices)
        if (v == value) return name;
    return "?";
}

// The points of a curve: [[t, value], ...], t strictly increasing in [0, 1];
// `read_value` reads one value at its path.
template <typename V, typename F>
bool read_curve(const json& v, const std::string& path, std::vector<std::string>& problems,
                std::vector<std::pair<float, V>>& out, F&& read_value) {
    if (!v.is_array() || v.empty()) {
        problems.push_back(path + ": expected a non-empty array of [t, value] points" +
                           (v.is_array() ? std::string(", got an empty array") : std::string()));
        return false;
    }
    for (size_t i = 0; i < v.size(); ++i) {
        const std::string at = path + "[" + std::to_string(i) + "]";
        if (!v[i].is_array() || v[i].size() != 2) {
            problems.push_back(at + ": expected [t, value]");
            return false;
        }
        float t = 0.0f;
        V value{};
        if (!read_number(v[i][0], 0.0, 1.0, false, at + "[0]", "", problems, t) ||
            !read_value(v[i][1], at + "[1]", value))
            return false;
        if (!out.empty() && !(t > out.back().first)) {
            problems.push_back(at + "[0]: " + number_text(t) + " does not increase on the point before it");
            return false;
        }
        out.emplace_back(t, value);
    }
    return true;
}

StrokeModifier parse_modifier(const json& v, const std::string& path, std::vector<std::string>& problems) {
    StrokeModifier m;
    if (!v.is_object()) {
        problems.push_back(path + ": expected an object with \"type\" and \"by\"");
        return m;
    }
    report_unknown(v, kModifierKeys, path, problems);
    if (!v.contains("type")) problems.push_back(path + ".type: missing (one of 'thickness', 'color', 'alpha', 'function')");
    else read_choice(v["type"], kChannels, path + ".type", problems, m.channel);
    if (m.channel == StrokeModifier::Channel::Function) {
        const std::vector<std::string> known = stroke_function_names();
        for (auto it = v.begin(); it != v.end(); ++it)
            if (it.key() != "type" && it.key() != "name")
                problems.push_back(path + "." + it.key() + ": a function modifier takes only \"name\"");
        if (!v.contains("name") || !v["name"].is_string()) {
            problems.push_back(path + ".name: missing (the name of a registered stroke function)");
        } else {
            m.function = v["name"].get<std::string>();
            if (std::find(known.begin(), known.end(), m.function) == known.end()) {
                std::string msg = path + ".name: no stroke function named '" + m.function + "'";
                const auto close = close_matches(m.function, known);
                if (!close.empty()) msg += " (did you mean '" + close.front() + "'?)";
                msg += known.empty() ? std::string("; none is registered (toonkit.register_stroke_modifier)")
                                     : "; registered: " + quoted_list(known);
                problems.push_back(msg);
            }
        }
        return m;
    }
    if (v.contains("name")) problems.push_back(path + ".name: only a function modifier takes a name");
    if (!v.contains("by"))
        problems.push_back(path + ".by: missing (one of 'along', 'distance', 'crease_angle', 'curvature', 'material')");
    else read_choice(v["by"], kInputs, path + ".by", problems, m.input);
    m.blend = m.channel == StrokeModifier::Channel::Color ? StrokeModifier::Blend::Replace
                                                          : StrokeModifier::Blend::Multiply;
    if (v.contains("blend")) read_choice(v["blend"], kBlends, path + ".blend", problems, m.blend);
    if (v.contains("influence")) read_number(v["influence"], 0.0, 1.0, false, path + ".influence", "", problems, m.influence);
    if (m.input == StrokeModifier::Input::Material) {
        if (m.channel != StrokeModifier::Channel::Color)
            problems.push_back(path + ".by: 'material' gives a colour: use it with \"type\": \"color\"");
        for (const char* key : {"range", "curve", "colors"})
            if (v.contains(key)) problems.push_back(path + "." + key + ": 'material' takes the material's colour as it is");
        return m;
    }
    if (v.contains("range")) {
        const json& r = v["range"];
        // (Within a float's range: a larger double does not convert.)
        const auto in_float = [](const json& x) {
            return x.is_number() && std::abs(x.get<double>()) <= double(std::numeric_limits<float>::max());
        };
        if (!r.is_array() || r.size() != 2 || !in_float(r[0]) || !in_float(r[1]) ||
            !(r[1].get<float>() > r[0].get<float>()))
            problems.push_back(path + ".range: expected [min, max] with min < max");
        else {
            m.range_min = r[0].get<float>();
            m.range_max = r[1].get<float>();
        }
    } else if (m.input != StrokeModifier::Input::Along) {
        problems.push_back(path + ".range: missing ([min, max] of the input, mapped to the curve's 0 and 1)");
    }
    if (m.channel == StrokeModifier::Channel::Color) {
        if (v.contains("curve")) problems.push_back(path + ".curve: a colour modifier takes \"colors\": [[t, [r, g, b]], ...]");
        if (!v.contains("colors")) problems.push_back(path + ".colors: missing ([[t, [r, g, b]], ...])");
        else
            read_curve(v["colors"], path + ".colors", problems, m.colors, [&](const json& c, const std::string& at, Vec3& out) {
                float rgb[3];
                if (!read_color(c, 3, at, problems, rgb)) return false;
                out = Vec3(rgb[0], rgb[1], rgb[2]);
                return true;
            });
    } else {
        if (v.contains("colors")) problems.push_back(path + ".colors: only a colour modifier takes colours; this one takes \"curve\"");
        if (!v.contains("curve")) problems.push_back(path + ".curve: missing ([[t, value], ...])");
        else {
            const double hi = m.channel == StrokeModifier::Channel::Alpha ? 1.0 : 64.0;
            read_curve(v["curve"], path + ".curve", problems, m.curve, [&](const json& c, const std::string& at, float& out) {
                return read_number(c, 0.0, hi, false, at, "", problems, out);
            });
        }
    }
    return m;
}

LineSelection parse_selection(const json& v, const std::string& path, std::vector<std::string>& problems) {
    LineSelection s;
    if (!v.is_object()) {
        problems.push_back(path + ": expected an object");
        return s;
    }
    report_unknown(v, kSelectKeys, path, problems);
    if (v.contains("edge_types")) read_strings(v["edge_types"], path + ".edge_types", problems, s.edge_types);
    if (v.contains("objects")) read_strings(v["objects"], path + ".objects", problems, s.objects);
    if (v.contains("materials")) read_strings(v["materials"], path + ".materials", problems, s.materials);
    if (v.contains("visibility")) {
        const json& vis = v["visibility"];
        const int all = std::numeric_limits<int>::max();
        if (vis == "visible") { s.qi_min = 0; s.qi_max = 0; }
        else if (vis == "hidden") { s.qi_min = 1; s.qi_max = all; }
        else if (vis == "all") { s.qi_min = 0; s.qi_max = all; }
        else if (vis.is_array() && vis.size() == 2 && vis[0].is_number_integer() && vis[1].is_number_integer() &&
                 vis[0].get<int64_t>() >= 0 && vis[1].get<int64_t>() >= vis[0].get<int64_t>() &&
                 vis[1].get<int64_t>() <= 255) {
            s.qi_min = vis[0].get<int>();
            s.qi_max = vis[1].get<int>();
        } else
            problems.push_back(path + ".visibility: expected 'visible', 'hidden', 'all' or [min, max] quantitative "
                                      "invisibility (integers, 0 <= min <= max <= 255)");
    }
    return s;
}

LineSet parse_line_set(const json& v, const std::string& path, const std::string& default_name,
                       std::optional<float>& simplify, std::vector<std::string>& problems) {
    LineSet set;
    set.name = default_name;
    if (!v.is_object()) {
        problems.push_back(path + ": expected a line set (an object)");
        return set;
    }
    report_unknown(v, kLineKeys, path, problems);
    LineStyle& st = set.style;
    if (v.contains("name")) {
        if (v["name"].is_string() && !v["name"].get<std::string>().empty()) set.name = v["name"].get<std::string>();
        else problems.push_back(path + ".name: expected a non-empty string");
    }
    if (v.contains("select")) set.select = parse_selection(v["select"], path + ".select", problems);
    if (v.contains("color")) {
        float c[3];
        if (read_color(v["color"], 3, path + ".color", problems, c)) st.color = Vec3(c[0], c[1], c[2]);
    }
    if (v.contains("alpha")) read_number(v["alpha"], 0.0, 1.0, false, path + ".alpha", "", problems, st.alpha);
    if (v.contains("width_unit")) {
        const json& u = v["width_unit"];
        if (u == "px") st.unit = LineStyle::Unit::Pixels;
        else if (u == "height") st.unit = LineStyle::Unit::HeightFraction;
        else problems.push_back(path + ".width_unit: expected 'px' or 'height'");
    }
    const bool px = st.unit == LineStyle::Unit::Pixels;
    const char* unit = px ? "(pixels)" : "(of the image height)";
    // Lengths in the set's unit: up to 64 px for a width and 10000 px for a
    // length, or the same share of a 640-pixel height.
    const double width_max = px ? 64.0 : 0.1, length_max = px ? 10000.0 : 16.0;
    if (v.contains("width")) read_number(v["width"], 0.0, width_max, true, path + ".width", unit, problems, st.width);
    if (v.contains("antialias")) {
        if (v["antialias"].is_boolean()) st.antialias = v["antialias"].get<bool>();
        else problems.push_back(path + ".antialias: expected true or false");
    }
    if (v.contains("caps")) read_choice(v["caps"], kCaps, path + ".caps", problems, st.cap);
    if (v.contains("join")) read_choice(v["join"], kJoins, path + ".join", problems, st.join);
    if (v.contains("chain")) {
        if (v["chain"].is_boolean()) st.chain = v["chain"].get<bool>();
        else problems.push_back(path + ".chain: expected true or false");
    }
    if (v.contains("split_angle"))
        read_number(v["split_angle"], 0.0, 180.0, false, path + ".split_angle", "(degrees; 0: no split)", problems,
                    st.split_angle);
    if (v.contains("split_length"))
        read_number(v["split_length"], 0.0, length_max, false, path + ".split_length", unit, problems, st.split_length);
    if (v.contains("min_length"))
        read_number(v["min_length"], 0.0, length_max, false, path + ".min_length", unit, problems, st.min_length);
    if (v.contains("sampling"))
        read_number(v["sampling"], 0.1, 64.0, false, path + ".sampling", "(output pixels)", problems, st.sampling);
    if (v.contains("dashes")) {
        const json& d = v["dashes"];
        if (!d.is_array() || d.empty() || d.size() % 2 != 0) {
            problems.push_back(path + ".dashes: expected [dash, gap, ...]: an even number of lengths " + unit);
        } else {
            for (size_t i = 0; i < d.size(); ++i) {
                float len = 0.0f;
                if (read_number(d[i], 0.0, length_max, true, path + ".dashes[" + std::to_string(i) + "]", unit,
                                problems, len))
                    st.dashes.push_back(len);
            }
        }
    }
    if (v.contains("modifiers")) {
        const json& m = v["modifiers"];
        if (!m.is_array()) problems.push_back(path + ".modifiers: expected an array of modifiers");
        else
            for (size_t i = 0; i < m.size(); ++i)
                st.modifiers.push_back(parse_modifier(m[i], path + ".modifiers[" + std::to_string(i) + "]", problems));
    }
    if (v.contains("simplify")) {
        float t = 0.0f;
        if (read_number(v["simplify"], 0.0, 4.0, false, path + ".simplify", "(output pixels)", problems, t)) {
            if (simplify && *simplify != t)
                problems.push_back(path + ".simplify: " + number_text(t) + " differs from an earlier set's " +
                                   number_text(*simplify) + " (centre lines are traced once a frame, for every set)");
            simplify = t;
        }
    }
    return set;
}

}  // namespace

Style Style::parse(const std::string& text, const std::string& source, Registry& registry,
                   const std::string& base_dir) {
    json doc;
    // Byte offset (1-based, as nlohmann counts) to "line:column".
    auto line_column = [&](size_t byte) {
        size_t line = 1, column = 1;
        for (size_t i = 0; i + 1 < byte && i < text.size(); ++i) {
            if (text[i] == '\n') { ++line; column = 1; } else { ++column; }
        }
        return std::to_string(line) + ":" + std::to_string(column);
    };
    try {
        doc = json::parse(text);
    } catch (const json::parse_error& e) {
        std::string what = e.what();
        auto pos = what.find("syntax error");
        if (pos != std::string::npos) what = what.substr(pos);
        throw Error(source + ":" + line_column(e.byte) + ": invalid JSON: " + what);
    } catch (const json::out_of_range& e) {
        // A number too large for a double ("number overflow parsing '1e999'"):
        // nlohmann gives no offset, so the number's first occurrence is named.
        std::string what = e.what();
        const auto open = what.find('\''), close = what.rfind('\'');
        size_t byte = 0;
        if (open != std::string::npos && close > open) {
            const size_t at = text.find(what.substr(open + 1, close - open - 1));
            if (at != std::string::npos) byte = at + 1;
        }
        auto pos = what.find("number overflow");
        if (pos != std::string::npos) what = what.substr(pos) + " (beyond the range of a double)";
        throw Error(source + (byte ? ":" + line_column(byte) : std::string()) + ": invalid JSON: " + what);
    }
    if (!doc.is_object()) throw Error(source + ": the style must be a JSON object");

    std::vector<std::string> problems;
    report_unknown(doc, kTopKeys, "", problems);

    Style style;
    style.source = source;
    if (doc.contains("shader")) {
        style.shader = parse_plugin_use(doc["shader"], "shader", PluginKind::Shader, registry, base_dir, problems);
    } else {
        style.shader = parse_plugin_use(json{{"plugin", "toon"}}, "shader", PluginKind::Shader, registry, base_dir,
                                        problems);
    }
    if (doc.contains("edges")) {
        const json& edges = doc["edges"];
        if (!edges.is_array()) {
            problems.push_back("edges: expected an array of edge plugins");
        } else {
            for (size_t i = 0; i < edges.size(); ++i)
                style.edges.push_back(parse_plugin_use(edges[i], "edges[" + std::to_string(i) + "]",
                                                       PluginKind::Edge, registry, base_dir, problems));
        }
    }
    if (doc.contains("lines")) {
        const json& lines = doc["lines"];
        std::optional<float> simplify;
        if (lines.is_object()) {
            style.line_sets = {parse_line_set(lines, "lines", "lines", simplify, problems)};
        } else if (lines.is_array()) {
            style.line_sets.clear();
            for (size_t i = 0; i < lines.size(); ++i) {
                const std::string path = "lines[" + std::to_string(i) + "]";
                style.line_sets.push_back(
                    parse_line_set(lines[i], path, "lineset" + std::to_string(i), simplify, problems));
                for (size_t k = 0; k < i; ++k)
                    if (style.line_sets[k].name == style.line_sets[i].name)
                        problems.push_back(path + ".name: '" + style.line_sets[i].name + "' is also lines[" +
                                           std::to_string(k) + "]'s name");
            }
        } else {
            problems.push_back("lines: expected a line set (an object) or an array of line sets");
        }
        if (simplify) style.simplify = *simplify;
    }
    if (doc.contains("background")) {
        float c[4];
        const json& b = doc["background"];
        if (b.is_array() && b.size() == 3 && read_color(b, 3, "background", problems, c))
            style.background = Vec4(c[0], c[1], c[2], 1.0f);
        else if (b.is_array() && b.size() == 4 && read_color(b, 4, "background", problems, c))
            style.background = Vec4(c[0], c[1], c[2], c[3]);
        else if (!(b.is_array() && (b.size() == 3 || b.size() == 4)))
            problems.push_back("background: expected [r, g, b] or [r, g, b, a]");
    }

    if (!problems.empty()) {
        std::string msg;
        for (size_t i = 0; i < problems.size(); ++i) msg += (i ? "\n" : "") + source + ": " + problems[i];
        throw Error(msg);
    }
    return style;
}

Style Style::load(const std::string& path, Registry& registry) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw Error(path + ": cannot open style file");
    std::stringstream ss;
    ss << in.rdbuf();
    return parse(ss.str(), path, registry, std::filesystem::path(path).parent_path().string());
}

Style Style::default_style(Registry& registry) {
    // The paper's look: a three-step ramp, outlines from normal
    // discontinuities (5x5 Sobel, as the paper prefers) and depth
    // discontinuities (the contour filter), combined, as centre lines, the
    // Sobel's threshold set from the frame (docs/design.md, "Style file",
    // says why). The shader is toon as
    // its table has it, so that the default style and {"plugin": "toon"}
    // shade alike: without the highlight, which is asked for
    // (docs/design.md, "Style file", says why).
    const char* text = R"({
      "shader": {"plugin": "toon",
                 "ramp": [[0.0, 0.3], [0.35, 0.6], [0.75, 1.0]]},
      "edges": [
        {"plugin": "sobel",   "source": "Nv", "size": 5, "threshold": "auto"},
        {"plugin": "contour", "source": "Z",  "kp": 0.2}
      ],
      "lines": {"color": [0, 0, 0], "width": 1.5},
      "background": [1, 1, 1, 1]
    })";
    return parse(text, "<default style>", registry);
}

namespace {

// JSON as a style file is written by hand: an object a key a line, an array
// that holds no object on one line ([[0.0, 0.3], [0.35, 0.6]]).
void write_json(const nlohmann::ordered_json& v, int depth, std::string& out) {
    const auto flat = [](const nlohmann::ordered_json& a, const auto& self) -> std::string {
        if (!a.is_array()) return a.dump();
        std::string text = "[";
        for (size_t i = 0; i < a.size(); ++i) text += (i ? ", " : "") + self(a[i], self);
        return text + "]";
    };
    const std::string pad(size_t(2 * (depth + 1)), ' '), close(size_t(2 * depth), ' ');
    if (v.is_object() && !v.empty()) {
        out += "{\n";
        size_t i = 0;
        for (auto it = v.begin(); it != v.end(); ++it, ++i) {
            out += pad + nlohmann::ordered_json(it.key()).dump() + ": ";
            write_json(it.value(), depth + 1, out);
            out += i + 1 < v.size() ? ",\n" : "\n";
        }
        out += close + "}";
    } else if (v.is_array() && std::any_of(v.begin(), v.end(), [](const auto& e) { return e.is_object(); })) {
        out += "[\n";
        for (size_t i = 0; i < v.size(); ++i) {
            out += pad;
            write_json(v[i], depth + 1, out);
            out += i + 1 < v.size() ? ",\n" : "\n";
        }
        out += close + "]";
    } else {
        out += flat(v, flat);
    }
}

}  // namespace

std::string Style::to_json() const {
    using ordered = nlohmann::ordered_json;
    auto value_json = [](const ParamValue& v) {
        return std::visit([](const auto& x) { return ordered(x); }, v);
    };
    // A float as the shortest decimal that reads back as the same float, so
    // a width of 1.5 or a colour of 0.1 is written as such.
    auto short_float = [](float v) {
        char text[32];
        const auto end = std::to_chars(text, text + sizeof text, v).ptr;  // shortest, any locale
        double shortest = double(v);
        std::from_chars(text, end, shortest);
        return ordered(shortest);
    };
    // Written as a style file is: a parameter named "group.key" under the
    // object "group" ({"specular": {"power": 40, ...}}), which also turns the
    // group's flag on; a flag that is off is written alone ("specular":
    // false), its group's values then being unused.
    auto use_json = [&](const PluginUse& u) {
        ordered j;
        j["plugin"] = u.plugin;
        for (const auto& [k, v] : u.params.values())
            if (k.find('.') == std::string::npos) j[k] = value_json(v);
        for (const auto& [k, v] : u.params.values()) {
            const size_t dot = k.find('.');
            if (dot == std::string::npos) continue;
            ordered& head = j[k.substr(0, dot)];
            if (head.is_boolean() && !head.get<bool>()) continue;
            if (!head.is_object()) head = ordered::object();
            head[k.substr(dot + 1)] = value_json(v);
        }
        return j;
    };
    ordered j;
    j["shader"] = use_json(shader);
    j["edges"] = ordered::array();
    for (const auto& e : edges) j["edges"].push_back(use_json(e));
    auto floats = [&](const std::vector<float>& v) {
        ordered a = ordered::array();
        for (float x : v) a.push_back(short_float(x));
        return a;
    };
    auto rgb = [&](const Vec3& c) { return ordered{short_float(c.x), short_float(c.y), short_float(c.z)}; };
    auto set_json = [&](const LineSet& set) {
        const LineStyle& st = set.style;
        ordered o;
        o["name"] = set.name;
        ordered sel = ordered::object();
        if (!set.select.edge_types.empty()) sel["edge_types"] = set.select.edge_types;
        const int all = std::numeric_limits<int>::max();
        if (set.select.qi_min == 0 && set.select.qi_max == 0) sel["visibility"] = "visible";
        else if (set.select.qi_min == 1 && set.select.qi_max == all) sel["visibility"] = "hidden";
        else if (set.select.qi_min == 0 && set.select.qi_max == all) sel["visibility"] = "all";
        else sel["visibility"] = {set.select.qi_min, set.select.qi_max};
        if (!set.select.objects.empty()) sel["objects"] = set.select.objects;
        if (!set.select.materials.empty()) sel["materials"] = set.select.materials;
        o["select"] = sel;
        o["color"] = rgb(st.color);
        o["alpha"] = short_float(st.alpha);
        o["width"] = short_float(st.width);
        o["width_unit"] = st.unit == LineStyle::Unit::Pixels ? "px" : "height";
        o["antialias"] = st.antialias;
        o["caps"] = choice_name(kCaps, st.cap);
        o["join"] = choice_name(kJoins, st.join);
        o["chain"] = st.chain;
        o["split_angle"] = short_float(st.split_angle);
        o["split_length"] = short_float(st.split_length);
        o["min_length"] = short_float(st.min_length);
        if (!st.dashes.empty()) o["dashes"] = floats(st.dashes);
        o["sampling"] = short_float(st.sampling);
        o["modifiers"] = ordered::array();
        for (const StrokeModifier& m : st.modifiers) {
            ordered mj;
            mj["type"] = choice_name(kChannels, m.channel);
            if (m.channel == StrokeModifier::Channel::Function) {
                mj["name"] = m.function;
                o["modifiers"].push_back(mj);
                continue;
            }
            mj["by"] = choice_name(kInputs, m.input);
            if (m.input != StrokeModifier::Input::Material) {
                mj["range"] = {short_float(m.range_min), short_float(m.range_max)};
                if (m.channel == StrokeModifier::Channel::Color) {
                    mj["colors"] = ordered::array();
                    for (const auto& [t, c] : m.colors) mj["colors"].push_back({short_float(t), rgb(c)});
                } else {
                    mj["curve"] = ordered::array();
                    for (const auto& [t, y] : m.curve) mj["curve"].push_back({short_float(t), short_float(y)});
                }
            }
            mj["blend"] = choice_name(kBlends, m.blend);
            mj["influence"] = short_float(m.influence);
            o["modifiers"].push_back(mj);
        }
        o["simplify"] = short_float(simplify);
        return o;
    };
    // One set that selects every visible line is written as the object the
    // first contract had; anything else as the array of sets.
    const bool single = line_sets.size() == 1 && line_sets[0].name == "lines" &&
                        line_sets[0].select.edge_types.empty() && line_sets[0].select.objects.empty() &&
                        line_sets[0].select.materials.empty() && line_sets[0].select.qi_min == 0 &&
                        line_sets[0].select.qi_max == 0;
    if (single) {
        j["lines"] = set_json(line_sets[0]);
        j["lines"].erase("name");
        j["lines"].erase("select");
    } else {
        j["lines"] = ordered::array();
        for (const LineSet& set : line_sets) j["lines"].push_back(set_json(set));
    }
    j["background"] = {short_float(background.x), short_float(background.y), short_float(background.z),
                       short_float(background.w)};
    std::string out;
    write_json(j, 0, out);
    return out;
}

}  // namespace toonkit
