// The style file: parsing and key-by-key validation against plugin schemas.
#include "toonkit/style.h"

#include "plugin/param_validation.h"
#include "toonkit/error.h"
#include "toonkit/registry.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace toonkit {

using nlohmann::json;

namespace {

std::string a_kind(PluginKind kind) { return kind == PluginKind::Shader ? "a shader" : "an edge"; }

const std::vector<std::string> kTopKeys{"shader", "edges", "lines", "background"};
const std::vector<std::string> kLineKeys{"color", "width", "width_unit", "antialias", "simplify"};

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
        if (!lines.is_object()) {
            problems.push_back("lines: expected an object");
        } else {
            report_unknown(lines, kLineKeys, "lines", problems);
            if (lines.contains("color")) {
                float c[3];
                if (read_color(lines["color"], 3, "lines.color", problems, c)) style.lines.color = Vec3(c[0], c[1], c[2]);
            }
            if (lines.contains("width_unit")) {
                const json& u = lines["width_unit"];
                if (u == "px") style.lines.unit = LineStyle::Unit::Pixels;
                else if (u == "height") style.lines.unit = LineStyle::Unit::HeightFraction;
                else problems.push_back("lines.width_unit: expected 'px' or 'height'");
            }
            if (lines.contains("width")) {
                const json& w = lines["width"];
                const double hi = style.lines.unit == LineStyle::Unit::Pixels ? 64.0 : 0.1;
                if (!w.is_number() || !(w.get<double>() > 0.0) || w.get<double>() > hi)
                {
                    char range[64];
                    std::snprintf(range, sizeof range, "(0, %g]", hi);
                    problems.push_back(std::string("lines.width: expected a number in ") + range + " (" +
                                       (style.lines.unit == LineStyle::Unit::Pixels ? "pixels" : "of the image height") +
                                       ")");
                }
                else
                    style.lines.width = w.get<float>();
            }
            if (lines.contains("antialias")) {
                if (lines["antialias"].is_boolean()) style.lines.antialias = lines["antialias"].get<bool>();
                else problems.push_back("lines.antialias: expected true or false");
            }
            if (lines.contains("simplify")) {
                const json& t = lines["simplify"];
                if (t.is_number() && t.get<double>() >= 0.0 && t.get<double>() <= 4.0)
                    style.lines.simplify = t.get<float>();
                else
                    problems.push_back("lines.simplify: expected a number in [0, 4] (output pixels)");
            }
        }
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
    j["lines"]["color"] = {short_float(lines.color.x), short_float(lines.color.y), short_float(lines.color.z)};
    j["lines"]["width"] = short_float(lines.width);
    j["lines"]["width_unit"] = lines.unit == LineStyle::Unit::Pixels ? "px" : "height";
    j["lines"]["antialias"] = lines.antialias;
    j["lines"]["simplify"] = short_float(lines.simplify);
    j["background"] = {short_float(background.x), short_float(background.y), short_float(background.z),
                       short_float(background.w)};
    std::string out;
    write_json(j, 0, out);
    return out;
}

}  // namespace toonkit
