// The toonkit._toonkit extension module. The `toonkit` package
// (python/toonkit/__init__.py) re-exports it and adds the Python-side
// conveniences (register_edge, register_shader, PluginInfo).
#include "bindings.h"

#include "toonkit/gbuffer.h"

#include <pybind11/eval.h>

#include <cerrno>
#include <cstring>

namespace toonkit::python {

bool file_is_missing(const std::string& path) {
    std::error_code ec;
    return std::filesystem::status(path, ec).type() == std::filesystem::file_type::not_found;
}

namespace {

// toonkit.MissingFileError: a new reference kept for the life of the process,
// as toonkit.PluginError is (plugin_bindings.cpp).
PyObject* g_missing_file_error = nullptr;

// Both a toonkit.Error (so `except toonkit.Error` still catches every error
// of the library, with the command line's message) and a FileNotFoundError
// (so `except FileNotFoundError` and `except OSError` work as for open()).
// str() is the library's message: OSError's own would be "[Errno 2] ...".
void make_missing_file_error(py::module_& m) {
    py::dict ns;
    ns["__name__"] = m.attr("__name__");
    ns["Error"] = m.attr("Error");
    py::exec(R"(
class MissingFileError(Error, FileNotFoundError):
    """A file named in the call does not exist: both a toonkit.Error and a
    FileNotFoundError. str() is the command line's message; errno, strerror and
    filename are set as for open()."""

    def __str__(self):
        return str(self.args[0]) if self.args else ""
)", ns);
    py::object cls = ns["MissingFileError"];
    m.attr("MissingFileError") = cls;
    g_missing_file_error = cls.inc_ref().ptr();
}

void raise_missing_file(const MissingFile& e) {
    py::object error = py::reinterpret_borrow<py::object>(g_missing_file_error)(e.what());
    error.attr("errno") = ENOENT;
    error.attr("strerror") = std::strerror(ENOENT);
    error.attr("filename") = e.path();
    PyErr_SetObject(g_missing_file_error, error.ptr());
}

}  // namespace

}  // namespace toonkit::python

PYBIND11_MODULE(_toonkit, m) {
    m.doc() = "toonkit: cel-shaded (toon) rendering of 3D scenes (the compiled core; import toonkit)";
    m.attr("__version__") = TOONKIT_VERSION_STRING;

    // toonkit::Error carries the message the command line prints (after its
    // "toonkit: " prefix); Python gets exactly that text. A ValueError: what
    // the library refuses is the input it was given (a file's contents, a
    // style, an option), so an ordinary `except ValueError` catches it.
    py::register_exception<toonkit::Error>(m, "Error", PyExc_ValueError);
    m.attr("Error").attr("__doc__") =
        "An error from toonkit (a ValueError): the message names the file, the place in it and\n"
        "what is wrong, exactly as the `toonkit` command prints it.";
    toonkit::python::make_missing_file_error(m);
    // Registered after Error's, so tried before it (pybind11 tries the most
    // recent translator first).
    py::register_exception_translator([](std::exception_ptr p) {
        try {
            if (p) std::rethrow_exception(p);
        } catch (const toonkit::python::MissingFile& e) {
            toonkit::python::raise_missing_file(e);
        }
    });

    toonkit::python::bind_scene(m);
    toonkit::python::bind_style(m);
    toonkit::python::bind_render(m);
    toonkit::python::bind_plugins(m);
    toonkit::python::bind_compare(m);

    m.def("channel_groups", &toonkit::channel_groups,
          "The G-buffer channel groups, in output order: Z, N, Nv, albedo, uv, id, A.");
    m.def("channels_of", &toonkit::channels_of, py::arg("group"),
          "The channels of a group: channels_of('N') == ['N.X', 'N.Y', 'N.Z'].");
}
