// The plugin registry from Python: listing, loading by path, and plugins
// written in Python.
//
// A Python plugin is a PluginHandle like a loaded library's: the registry,
// style validation and `plugins()` cannot tell them apart. It is not tiled
// (Tiling::WholeFrame): the pipeline calls it once per frame, from the
// rendering thread, with the whole working-resolution G-buffer; it takes the
// GIL for the call, hands the channels it reads to the function as read-only
// numpy views, and converts and checks the array it gets back.
//
// Why not per tile, releasing the GIL between tiles: only one thread runs
// Python at a time, so the workers' tiles would queue for the GIL, and numpy
// lets it go only inside its own loops, which on a tile's small arrays are a
// small part of each call (the rest is interpreter work per call). One call
// on whole-frame arrays does the same arithmetic in the fewest, longest numpy
// loops; the C++ stages before and after still run on every core.
//
// Registering a name again from Python replaces the plugin registered under
// it (Registry::Replace::Added; toonkit/__init__.py warns); a render already
// running keeps the handle it began with.
#include "bindings.h"

#include "toonkit/stroke_builder.h"

#include "toonkit/registry.h"

#include <algorithm>
#include <limits>
#include <map>

namespace toonkit::python {

namespace {

// toonkit.PluginError; a new reference kept for the life of the process (it
// must outlive every stashed exception, and the interpreter's teardown order
// is not ours to know).
PyObject* g_plugin_error = nullptr;

// Stashed exceptions, by token. Only touched with the GIL held.
std::map<uint64_t, py::object>& pending_exceptions() {
    static auto* table = new std::map<uint64_t, py::object>();  // never destroyed: see g_plugin_error
    return *table;
}

ParamType parse_param_type(const std::string& name, const std::string& where) {
    if (const std::optional<ParamType> type = param_type_named(name)) return *type;
    throw py::value_error(where + ": unknown parameter type '" + name + "' (expected " + param_type_names_text() +
                          ")");
}

// A parameter default, converted strictly by the declared type.
ParamValue param_value(ParamType type, const py::handle& v, const std::string& where) {
    auto bad = [&](const char* expected) {
        return py::value_error(where + ": expected " + std::string(expected) + ", got " + describe_object(v));
    };
    auto numbers = [&](const py::handle& seq) {
        std::vector<double> out;
        if (!py::isinstance<py::sequence>(seq) || py::isinstance<py::str>(seq)) throw bad("a list of numbers");
        for (const auto& x : py::reinterpret_borrow<py::sequence>(seq)) {
            if (!py::isinstance<py::float_>(x) && !py::isinstance<py::int_>(x)) throw bad("a list of numbers");
            out.push_back(x.cast<double>());
        }
        return out;
    };
    switch (type) {
        case ParamType::Bool:
            if (!py::isinstance<py::bool_>(v)) throw bad("True or False");
            return v.cast<bool>();
        case ParamType::Int:
        case ParamType::IntChoice:
            if (py::isinstance<py::bool_>(v) || !py::isinstance<py::int_>(v)) throw bad("an int");
            return v.cast<int64_t>();
        case ParamType::Float:
            if (py::isinstance<py::bool_>(v) || !(py::isinstance<py::float_>(v) || py::isinstance<py::int_>(v)))
                throw bad("a number");
            return v.cast<double>();
        case ParamType::String:
        case ParamType::Enum:
        case ParamType::Path:
            if (!py::isinstance<py::str>(v)) throw bad("a string");
            return v.cast<std::string>();
        case ParamType::Color: {
            auto c = numbers(v);
            if (c.size() != 3) throw bad("[r, g, b]");
            return c;
        }
        case ParamType::FloatList: return numbers(v);
        case ParamType::Ramp: {
            RampSteps steps;
            if (!py::isinstance<py::sequence>(v)) throw bad("[[index, shade], ...]");
            for (const auto& s : py::reinterpret_borrow<py::sequence>(v)) {
                auto pair = numbers(s);
                if (pair.size() != 2) throw bad("[[index, shade], ...]");
                steps.push_back({pair[0], pair[1]});
            }
            return steps;
        }
    }
    throw bad("a value");
}

// A default within the declared range (the style validator would refuse it
// in a file, so it must not slip in as a default either).
void check_default_in_range(const ParamSpec& s, const std::string& where) {
    std::vector<double> values;
    if (auto* d = std::get_if<double>(&s.default_value)) values.push_back(*d);
    if (auto* i = std::get_if<int64_t>(&s.default_value)) values.push_back(double(*i));
    if (auto* l = std::get_if<std::vector<double>>(&s.default_value)) values = *l;
    if (auto* r = std::get_if<RampSteps>(&s.default_value))
        for (const auto& step : *r) values.insert(values.end(), step.begin(), step.end());
    for (double v : values)
        if (!(s.min_exclusive ? v > s.min : v >= s.min) || !(v <= s.max))
            throw py::value_error(where + ": default " + format_value(s.default_value) + " is outside the range");
    if (s.type == ParamType::Enum) {
        const auto& def = std::get<std::string>(s.default_value);
        bool found = false;
        for (const auto& c : s.choices) found = found || c == def;
        if (!found) throw py::value_error(where + ": default '" + def + "' is not one of its choices");
    }
    if (s.type == ParamType::IntChoice) {
        const int64_t def = std::get<int64_t>(s.default_value);
        if (std::find(s.int_choices.begin(), s.int_choices.end(), def) == s.int_choices.end())
            throw py::value_error(where + ": default " + std::to_string(def) + " is not one of its choices");
    }
}

// One parameter from the dict toonkit/__init__.py normalizes every
// declaration to: {name, type, default, min, max, min_exclusive, choices,
// doc, required}.
ParamSpec param_spec(const py::dict& d, const std::string& plugin) {
    ParamSpec s;
    s.name = d["name"].cast<std::string>();
    const std::string where = "plugin '" + plugin + "': parameter '" + s.name + "'";
    if (s.name.empty() || s.name == "plugin")
        throw py::value_error("plugin '" + plugin + "': a parameter cannot be named '" + s.name + "'");
    s.type = parse_param_type(d["type"].cast<std::string>(), where);
    s.doc = d["doc"].cast<std::string>();
    s.required = d["required"].cast<bool>();
    if (s.type == ParamType::Color) s.min = 0.0;
    if (!d["min"].is_none()) s.min = d["min"].cast<double>();
    if (!d["max"].is_none()) s.max = d["max"].cast<double>();
    s.min_exclusive = d["min_exclusive"].cast<bool>();
    if (s.type == ParamType::IntChoice) {
        s.int_choices = d["choices"].cast<std::vector<int64_t>>();
        if (s.int_choices.empty()) throw py::value_error(where + ": an int choice needs choices");
    } else {
        s.choices = d["choices"].cast<std::vector<std::string>>();
        if (s.type == ParamType::Enum && s.choices.empty()) throw py::value_error(where + ": an enum needs choices");
    }
    if (!s.required) {
        s.default_value = param_value(s.type, d["default"], where + " default");
        check_default_in_range(s, where);
    }
    return s;
}

ChannelSet groups_from(const py::handle& list, const std::string& plugin) {
    ChannelSet out;
    if (py::isinstance<py::str>(list))
        throw py::value_error("plugin '" + plugin + "': reads: expected a list of channel groups, got a str");
    for (const auto& g : list.cast<std::vector<std::string>>()) {
        if (!is_channel_group(g)) {
            std::string known;
            for (const auto& k : channel_groups()) known += (known.empty() ? "" : ", ") + k;
            throw py::value_error("plugin '" + plugin + "': reads unknown channel group '" + g + "' (groups: " +
                                  known + ")");
        }
        out.insert(g);
    }
    return out;
}

// Runs `body` (which calls Python) and turns whatever it raises into a
// PythonPluginFailure naming the plugin and the step; the exception itself is
// stashed for render() to raise. ValueErrors from our own checks stay
// ValueErrors; anything fn raised becomes a toonkit.PluginError whose
// __cause__ is the original.
template <typename F>
void call_python(const std::string& plugin, const char* step, F&& body) {
    std::string message;
    py::object exception;
    try {
        body();
        return;
    } catch (py::error_already_set& e) {
        message = "plugin '" + plugin + "': " + step + " failed: " + e.what();
        exception = py::reinterpret_borrow<py::object>(g_plugin_error)(message);
        exception.attr("__cause__") = e.value();
    } catch (const py::value_error& e) {
        message = e.what();
        exception = py::reinterpret_borrow<py::object>(PyExc_ValueError)(message);
    }
    throw PythonPluginFailure(message, stash_python_exception(exception));
}

class PythonInstance final : public PluginInstance {
public:
    PythonInstance(const PluginInfo& info, py::object fn, py::object params, ChannelSet reads)
        : m_name(info.name), m_fn(std::move(fn)), m_params(std::move(params)),
          m_reads(std::move(reads)) {}
    ~PythonInstance() override {
        // Let go of the Python objects now, with the GIL; the members'
        // destructors run after this body, without it, on null handles.
        py::gil_scoped_acquire gil;
        m_fn = py::object();
        m_params = py::object();
    }

    void prepare(const RenderContext&) override {}
    std::optional<std::string> skip_reason(const RenderContext&) override { return std::nullopt; }
    void lines(const RenderContext&, std::vector<Polyline>&) override {}

    void detect(const RenderContext& ctx, const Rect&, Plane& out) override {
        py::gil_scoped_acquire gil;
        call_python(m_name, "detect", [&] {
            py::object result = m_fn(channels(ctx), m_params);
            py::array a = float_array(result, {{ctx.height, ctx.width}},
                                              "plugin '" + m_name + "': the edge strength fn returned");
            const float* src = static_cast<const float*>(a.data());
            float lo = std::numeric_limits<float>::infinity(), hi = -lo;
            bool finite = true;
            for (size_t i = 0; i < out.size(); ++i) {
                lo = std::min(lo, src[i]);
                hi = std::max(hi, src[i]);
                finite = finite && std::isfinite(src[i]);
            }
            if (!finite || lo < 0.0f || hi > 1.0f)
                throw py::value_error("plugin '" + m_name + "': the edge strength fn returned must lie in [0, 1], got " +
                                      (finite ? "values in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]"
                                              : std::string("non-finite values")) +
                                      " (numpy.clip it)");
            std::copy(src, src + out.size(), out.data());
        });
    }

    void shade(const RenderContext& ctx, const Rect&, ImageRGBA& out) override {
        py::gil_scoped_acquire gil;
        call_python(m_name, "shade", [&] {
            py::object result = m_fn(channels(ctx), m_params);
            py::array a = float_array(result, {{ctx.height, ctx.width, 3}, {ctx.height, ctx.width, 4}},
                                              "plugin '" + m_name + "': the colour fn returned");
            const float* src = static_cast<const float*>(a.data());
            const int step = int(a.shape(2));
            const size_t pixels = size_t(ctx.width) * size_t(ctx.height);
            float* dst = out.data();
            for (size_t p = 0; p < pixels; ++p)
                for (int k = 0; k < 3; ++k) dst[p * 4 + k] = src[p * step + k];
        });
    }

private:
    // The channels of the groups this instance reads, as read-only views.
    py::dict channels(const RenderContext& ctx) const {
        py::dict out;
        for (const auto& group : m_reads)
            for (const auto& c : channels_of(group)) out[py::str(c)] = plane_view(ctx.frame.plane(c), false);
        return out;
    }

    std::string m_name;
    py::object m_fn;
    py::object m_params;  // a dict
    ChannelSet m_reads;
};

class PythonHandle final : public PluginHandle {
public:
    PythonHandle(PluginInfo info, py::object fn, py::object reads)
        : m_info(std::move(info)), m_fn(std::move(fn)) {
        if (PyCallable_Check(reads.ptr())) m_reads_fn = std::move(reads);
        else m_reads = groups_from(reads, m_info.name);
    }
    ~PythonHandle() override {
        // The registry is a static: it may be destroyed after the interpreter,
        // when these objects can only be let go of, not released.
        if (Py_IsInitialized()) {
            py::gil_scoped_acquire gil;
            m_fn = py::object();
            m_reads_fn = py::object();
        } else {
            m_fn.release();
            m_reads_fn.release();
        }
    }

    const PluginInfo& info() const override { return m_info; }
    const std::string& path() const override { return m_path; }
    ChannelSet reads(const Params& params) const override {
        if (!m_reads_fn) return m_reads;
        py::gil_scoped_acquire gil;
        ChannelSet out;
        call_python(m_info.name, "reads", [&] { out = groups_from(m_reads_fn(params_to_dict(params)), m_info.name); });
        return out;
    }
    std::unique_ptr<PluginInstance> create(const Params& params) const override {
        ChannelSet groups = reads(params);
        py::gil_scoped_acquire gil;
        return std::make_unique<PythonInstance>(m_info, m_fn, params_to_dict(params), std::move(groups));
    }

private:
    PluginInfo m_info;
    std::string m_path = "<python>";
    py::object m_fn;
    py::object m_reads_fn;
    ChannelSet m_reads;
};

py::dict plugin_dict(const PluginHandle& h) {
    const PluginInfo& info = h.info();
    py::dict d;
    d["name"] = info.name;
    d["kind"] = to_string(info.kind);
    if (info.kind == PluginKind::Edge) d["output"] = info.output == EdgeOutput::Lines ? "lines" : "image";
    d["path"] = h.path();
    d["doc"] = info.doc;
    py::list params;
    for (const auto& s : info.params) {
        py::dict p;
        p["name"] = s.name;
        p["type"] = to_string(s.type);
        p["default"] = s.required ? py::object(py::none()) : param_to_python(s.default_value);
        p["min"] = s.min;
        p["max"] = s.max;
        p["min_exclusive"] = s.min_exclusive;
        if (s.type == ParamType::IntChoice) p["choices"] = s.int_choices;
        else p["choices"] = s.choices;
        p["doc"] = s.doc;
        p["required"] = s.required;
        p["allows_auto"] = s.allow_auto;
        params.append(p);
    }
    d["parameters"] = params;
    d["tiled"] = info.tiling == Tiling::PerTile;
    return d;
}

}  // namespace

uint64_t stash_python_exception(py::object exception) {
    static uint64_t next = 0;
    pending_exceptions()[++next] = std::move(exception);
    return next;
}

void raise_stashed(const PythonPluginFailure& failure) {
    auto& table = pending_exceptions();
    auto it = table.find(failure.token());
    if (it == table.end()) throw Error(failure.what());
    py::object exception = std::move(it->second);
    table.erase(it);
    PyErr_SetObject(reinterpret_cast<PyObject*>(Py_TYPE(exception.ptr())), exception.ptr());
    throw py::error_already_set();
}

void bind_plugins(py::module_& m) {
    g_plugin_error = PyErr_NewExceptionWithDoc(
        "toonkit.PluginError",
        "A plugin written in Python raised while rendering; the message names the plugin,\n"
        "and __cause__ is the exception its function raised.",
        m.attr("Error").ptr(), nullptr);
    if (!g_plugin_error) throw py::error_already_set();
    m.attr("PluginError") = py::reinterpret_borrow<py::object>(g_plugin_error);

    m.def(
        "plugins",
        [] {
            py::list out;
            for (const PluginHandle* h : Registry::global().list()) out.append(plugin_dict(*h));
            return out;
        },
        "Every known plugin (built-in folder, TOONKIT_PLUGIN_PATH, loaded by path, registered\n"
        "from Python) as dicts: name, kind, output, path, doc, parameters, tiled.");
    m.def(
        "param_type_names",
        [] {
            std::vector<std::string> out;
            for (ParamType t : param_types()) out.push_back(to_string(t));
            return out;
        },
        "The names of the parameter types a plugin's table can declare.");
    m.def("plugin_scan_errors", [] { return Registry::global().scan_errors(); },
          "Plugin files refused while scanning the plugin folders, with the reasons.");
    m.def(
        "load_plugin",
        [](const std::filesystem::path& path) {
            return plugin_dict(reading({path.string()}, [&]() -> const PluginHandle& {
                return Registry::global().load_path(path.string());
            }));
        },
        py::arg("path"),
        "Loads a plugin library by path and returns its description. Raises toonkit.Error\n"
        "naming the file for anything that is not a loadable toonkit plugin of this ABI version.");
    m.def(
        "_register_plugin",
        [](const std::string& kind, const std::string& name, const py::object& reads, const py::object& fn,
           const py::list& params, const std::string& doc) {
            if (name.empty()) throw py::value_error("a plugin needs a name");
            if (!PyCallable_Check(fn.ptr()))
                throw py::type_error("plugin '" + name + "': fn must be callable, got " + describe_object(fn));
            PluginInfo info;
            info.name = name;
            if (kind == "shader") info.kind = PluginKind::Shader;
            else if (kind == "edge") info.kind = PluginKind::Edge;
            else throw py::value_error("unknown plugin kind '" + kind + "'");
            info.doc = doc;
            for (const auto& p : params) info.params.push_back(param_spec(p.cast<py::dict>(), name));
            info.tiling = Tiling::WholeFrame;
            info.radius = 0;
            auto handle = std::make_shared<PythonHandle>(std::move(info), fn, reads);
            // A name registered from Python before is taken over (the cell
            // that defines a plugin is run again); a library's never is.
            bool replaced = false;
            const PluginHandle& added = Registry::global().add(std::move(handle), Registry::Replace::Added, &replaced);
            return py::make_tuple(plugin_dict(added), replaced);
        },
        py::arg("kind"), py::arg("name"), py::arg("reads"), py::arg("fn"), py::arg("params"), py::arg("doc"),
        "Registers a Python plugin (use register_edge / register_shader); returns (its description,\n"
        "whether it replaced one registered from Python under that name).");
    m.def(
        "_register_stroke_modifier",
        [](const std::string& name, const py::object& fn) {
            if (name.empty()) throw py::value_error("a stroke modifier needs a name");
            if (fn.is_none()) {
                register_stroke_function(name, {});
                return;
            }
            if (!PyCallable_Check(fn.ptr()))
                throw py::type_error("stroke modifier '" + name + "': fn must be callable, got " + describe_object(fn));
            // Held for as long as it is registered; let go with the GIL, or
            // not at all once the interpreter is gone (at exit).
            std::shared_ptr<py::object> held(new py::object(fn), [](py::object* o) {
                if (!Py_IsInitialized()) {
                    o->release();
                    delete o;
                    return;
                }
                py::gil_scoped_acquire gil;
                delete o;
            });
            register_stroke_function(name, [name, held](std::vector<Stroke>& strokes) {
                py::gil_scoped_acquire gil;
                call_python(name, "stroke modifier", [&] {
                    py::list list;
                    for (const Stroke& s : strokes) list.append(stroke_to_dict(s));
                    py::object result = (*held)(list);
                    const py::object edited = result.is_none() ? py::object(list) : result;
                    if (!py::isinstance<py::list>(edited))
                        throw py::value_error("stroke modifier '" + name +
                                              "': expected it to return None (edited in place) or a list of "
                                              "strokes, got " + describe_object(edited));
                    std::vector<Stroke> out;
                    const py::list l = edited.cast<py::list>();
                    for (size_t k = 0; k < l.size(); ++k) {
                        Stroke s = stroke_from_dict(l[k], "stroke modifier '" + name + "': stroke " + std::to_string(k));
                        s.cap = k < strokes.size() ? strokes[k].cap : (strokes.empty() ? s.cap : strokes[0].cap);
                        s.join = k < strokes.size() ? strokes[k].join : (strokes.empty() ? s.join : strokes[0].join);
                        out.push_back(std::move(s));
                    }
                    strokes = std::move(out);
                });
            });
        },
        py::arg("name"), py::arg("fn"),
        "Registers a stroke modifier written in Python (use register_stroke_modifier); fn None removes it.");
}

}  // namespace toonkit::python
