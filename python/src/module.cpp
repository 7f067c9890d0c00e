// The toonkit._toonkit extension module. The `toonkit` package
// (python/toonkit/__init__.py) re-exports it and adds the Python-side
// conveniences (register_edge, register_shader, PluginInfo).
#include "bindings.h"

#include "toonkit/gbuffer.h"

PYBIND11_MODULE(_toonkit, m) {
    m.doc() = "toonkit: cel-shaded (toon) rendering of 3D scenes (the compiled core; import toonkit)";
    m.attr("__version__") = TOONKIT_VERSION_STRING;

    // toonkit::Error carries the message the command line prints (after its
    // "toonkit: " prefix); Python gets exactly that text.
    py::register_exception<toonkit::Error>(m, "Error", PyExc_RuntimeError);
    m.attr("Error").attr("__doc__") =
        "An error from toonkit: the message names the file, the place in it and what is wrong,\n"
        "exactly as the `toonkit` command prints it.";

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
