// toonkit.Style: from a file, a dict or JSON text, always through
// Style::parse, so a dict gets the same checks and messages as a file.
#include "bindings.h"

#include "toonkit/registry.h"
#include "toonkit/style.h"

namespace toonkit::python {

namespace {

using StylePtr = std::shared_ptr<Style>;

py::object json_loads(const std::string& text) { return py::module_::import("json").attr("loads")(text); }

py::dict use_dict(const PluginUse& use) {
    py::dict d;
    d["plugin"] = use.plugin;
    for (const auto& [name, value] : use.params.values()) d[py::str(name)] = param_to_python(value);
    return d;
}

}  // namespace

// A dict as JSON text (bindings.h). numpy values (a ramp as an array, a float32 scalar)
// become lists and numbers; NaN and infinity are refused, since JSON has
// neither.
std::string dict_to_json(const py::dict& spec) {
    py::cpp_function numpy_to_plain([](const py::object& o) -> py::object {
        if (py::hasattr(o, "tolist")) return o.attr("tolist")();
        throw py::type_error("Object of type " + py::str(py::type::handle_of(o).attr("__name__")).cast<std::string>() +
                             " is not JSON serializable");
    });
    return py::module_::import("json")
        .attr("dumps")(spec, py::arg("default") = numpy_to_plain, py::arg("allow_nan") = false)
        .cast<std::string>();
}

std::shared_ptr<Style> style_from(const py::object& style, const char* what) {
    Registry& registry = Registry::global();
    if (style.is_none()) return std::make_shared<Style>(Style::default_style(registry));
    if (py::isinstance<Style>(style)) return style.cast<StylePtr>();
    if (py::isinstance<py::dict>(style))
        return std::make_shared<Style>(Style::parse(dict_to_json(style.cast<py::dict>()), "<style dict>", registry));
    throw py::type_error(std::string(what) + ": expected a toonkit.Style, a dict shaped like a style file or None, got " +
                         describe_object(style) + "; use toonkit.Style.load(path) for a file");
}

void bind_style(py::module_& m) {
    py::class_<Style, StylePtr> s(
        m, "Style",
        "A style: the shader, the edge detectors, the line look and the background.\n\n"
        "Style() is the default cel style; Style({...}) takes a dict shaped like a style\n"
        "file (docs/design.md, 'Style file'); Style.load(path) reads a file. Every key is checked\n"
        "against the plugins' parameter tables; problems raise toonkit.Error with the same\n"
        "message as on the command line, naming the source and the JSON path.");
    s.def(py::init([](const py::object& spec, const std::string& source) {
              Registry& registry = Registry::global();
              if (spec.is_none()) return std::make_shared<Style>(Style::default_style(registry));
              if (!py::isinstance<py::dict>(spec))
                  throw py::type_error("Style: expected a dict (or None for the default style), got " +
                                       describe_object(spec) + "; use Style.load(path) for a file");
              const std::string text = dict_to_json(spec.cast<py::dict>());
              return std::make_shared<Style>(Style::parse(text, source, registry));
          }),
          py::arg("spec") = py::none(), py::arg("source") = "<style dict>",
          "Style(spec=None, source='<style dict>'): the default style, or one from a dict;\n"
          "`source` names it in messages.");
    s.def_static(
        "load",
        [](const std::filesystem::path& path) {
            return reading({path.string()},
                           [&] { return std::make_shared<Style>(Style::load(path.string(), Registry::global())); });
        },
        py::arg("path"),
        "Reads a style file (JSON); toonkit.MissingFileError (also a FileNotFoundError) when there\n"
        "is no such file.");
    s.def_static(
        "parse",
        [](const std::string& text, const std::string& source) {
            return std::make_shared<Style>(Style::parse(text, source, Registry::global()));
        },
        py::arg("text"), py::arg("source") = "<string>", "Parses style JSON text; `source` names it in messages.");
    s.def_readonly("source", &Style::source, "Where the style came from (a file name, '<style dict>', ...).");
    s.def_property_readonly(
        "shader", [](const Style& st) { return use_dict(st.shader); },
        "The shader as a dict: {'plugin': name, ...every parameter, defaults filled in}.");
    s.def_property_readonly(
        "edges",
        [](const Style& st) {
            py::list out;
            for (const auto& e : st.edges) out.append(use_dict(e));
            return out;
        },
        "The edge detectors, a list of dicts like `shader`.");
    s.def_property_readonly(
        "lines",
        [](const Style& st) {
            py::object doc = json_loads(st.to_json());
            return py::object(doc["lines"]);
        },
        "The line look: {'color', 'width', 'width_unit', 'antialias'}.");
    s.def_property_readonly("background", [](const Style& st) { return st.background; }, "Linear RGBA background, a (4,) array.");
    s.def("to_json", &Style::to_json, "The style as JSON text, every parameter written out.");
    s.def(
        "to_dict", [](const Style& st) { return json_loads(st.to_json()); },
        "The style as a dict (edit it and make a new Style from it).");
    s.def("__repr__", [](const Style& st) {
        std::string edges;
        for (const auto& e : st.edges) edges += (edges.empty() ? "" : ", ") + e.plugin;
        return "<toonkit.Style from '" + st.source + "': shader " + st.shader.plugin + ", edges [" + edges + "]>";
    });
}

}  // namespace toonkit::python
