// bindings.h: what the translation units of the toonkit._toonkit module
// share: the glm <-> Python conversions, the numpy views of toonkit's buffers,
// the conversion of arrays coming in, and one bind_* function per part.
//
// Conventions of the module (stated once, here):
//   - vectors (Vec2/3/4) go out as new read-only float32 numpy arrays of shape
//     (N,) (arithmetic works: cam.position * 1.3; read-only, so that writing
//     into one is an error rather than an edit that goes nowhere) and come in
//     as any array-like of N numbers (a list, a tuple, a numpy array of any
//     number dtype); matrices go out as (4, 4) float32 numpy arrays in the
//     usual row-major reading (m[row, col], translation in the last column)
//     and come in as any (4, 4) array-like;
//   - buffers owned by toonkit (Plane, ImageRGBA) go out as numpy views
//     without a copy, whose base keeps the storage alive;
//   - file paths are taken as str or os.PathLike (std::filesystem::path);
//   - arrays coming in (images, planes, a plugin's result) may be any
//     array-like of numbers: converted to C-contiguous float32 (no copy when
//     they are already), and refused with a ValueError that says what was
//     expected only when the shape is wrong or they are not numbers.
#pragma once

#include "toonkit/error.h"
#include "toonkit/image.h"
#include "toonkit/math.h"
#include "toonkit/params.h"
#include "toonkit/pipeline.h"
#include "toonkit/strokes.h"
#include "toonkit/style.h"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

namespace py = pybind11;

namespace toonkit::python {

// `object` as a numpy array of numbers (bool, integer or float dtype) without
// converting its dtype: an ndarray as it is, anything else through
// numpy.asarray. Otherwise (strings, None, ragged lists, objects) throws
// py::value_error "<what>, got <describe_object>".
py::array number_array(py::handle object, const std::string& what);
// An array-like of exactly `count` finite numbers (shape (count,)), as
// doubles; else py::value_error. `what` prefixes the message ("color: ").
std::vector<double> numbers_from(py::handle object, size_t count, const std::string& what);
// "a float64 array of shape (3, 4)", "a list", ...: for messages.
std::string describe_object(py::handle object);

}  // namespace toonkit::python

namespace pybind11::detail {

// glm::vec<N, float> <-> an array-like of N finite numbers / a read-only
// float32 numpy array of shape (N,).
template <int N>
struct type_caster<glm::vec<N, float, glm::defaultp>> {
    using Vec = glm::vec<N, float, glm::defaultp>;
    PYBIND11_TYPE_CASTER(Vec, const_name("numpy.ndarray[float32[") + const_name<N>() + const_name("]]"));

    bool load(handle src, bool) {
        if (!src || src.is_none() || PyUnicode_Check(src.ptr()) || PyBytes_Check(src.ptr())) return false;
        if (!PySequence_Check(src.ptr()) && !hasattr(src, "__array__") && !hasattr(src, "__array_interface__"))
            return false;
        const std::vector<double> v = toonkit::python::numbers_from(src, N, "");
        for (int i = 0; i < N; ++i) value[i] = float(v[size_t(i)]);
        return true;
    }
    static handle cast(const Vec& v, return_value_policy, handle) {
        array_t<float> out(N);
        for (int i = 0; i < N; ++i) out.mutable_at(i) = v[i];
        detail::array_proxy(out.ptr())->flags &= ~detail::npy_api::NPY_ARRAY_WRITEABLE_;
        return out.release();
    }
};

// glm::mat4 (column-major) <-> a (4, 4) array read as m[row, col].
template <>
struct type_caster<glm::mat4> {
    PYBIND11_TYPE_CASTER(glm::mat4, const_name("numpy.ndarray[float32[4, 4]]"));

    bool load(handle src, bool) {
        if (!src || src.is_none() || PyUnicode_Check(src.ptr()) || PyBytes_Check(src.ptr())) return false;
        if (!PySequence_Check(src.ptr()) && !hasattr(src, "__array__") && !hasattr(src, "__array_interface__"))
            return false;
        array arr = toonkit::python::number_array(src, "expected a 4x4 matrix");
        if (arr.ndim() != 2 || arr.shape(0) != 4 || arr.shape(1) != 4)
            throw value_error("expected a 4x4 matrix, got " + toonkit::python::describe_object(src));
        auto a = array_t<double, array::c_style | array::forcecast>::ensure(arr);
        for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c) {
                const double v = a.at(r, c);
                if (!std::isfinite(v)) throw value_error("expected a matrix of finite numbers");
                value[c][r] = float(v);
            }
        return true;
    }
    static handle cast(const glm::mat4& m, return_value_policy, handle) {
        array_t<float> out({4, 4});
        auto w = out.mutable_unchecked<2>();
        for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c) w(r, c) = m[c][r];
        return out.release();
    }
};

}  // namespace pybind11::detail

namespace toonkit::python {

// A numpy view of `data` with the given shape (C order, float32) whose base
// holds `storage`, so the array outlives whatever owned the buffer.
py::array float_view(std::shared_ptr<toonkit::PixelStorage> storage, float* data, std::vector<py::ssize_t> shape,
                     bool writable);
// Views of toonkit's buffers: (H, W) and (H, W, 4).
py::array plane_view(const Plane& plane, bool writable);
py::array image_view(const ImageRGBA& image, bool writable);

// `object` (any array-like of numbers) as a C-contiguous float32 array whose
// shape matches `shape` (-1: any size; several shapes: any of them): the
// array itself when it already is one, else a converted copy. Otherwise
// throws py::value_error "<what>: expected an array of shape ..., got ...".
py::array float_array(py::handle object, const std::vector<std::vector<py::ssize_t>>& shapes,
                      const std::string& what);

// A stroke as Python sees it (toonkit.Frame.strokes, stroke modifiers):
// {'points': (N, 2), 'width': (N,), 'color': (N, 3), 'alpha': (N,) float32
// arrays, 'kind', 'detector', 'cap', 'join'}; and back, checking the arrays'
// shapes ("<what>: 'width': expected ...").
py::dict stroke_to_dict(const Stroke& stroke);
Stroke stroke_from_dict(py::handle object, const std::string& what);

// A file named in a call does not exist. Python gets it as
// toonkit.MissingFileError, both a toonkit.Error and a FileNotFoundError,
// with the library's message and `filename` set (module.cpp).
class MissingFile : public Error {
public:
    MissingFile(const std::string& message, std::string path) : Error(message), m_path(std::move(path)) {}
    const std::string& path() const { return m_path; }

private:
    std::string m_path;
};

bool file_is_missing(const std::string& path);

// Runs `read`, which reads the files `paths`. The library reports a file it
// cannot open with its own message (the command line's), not with a type;
// when one of those files does not exist, the toonkit::Error becomes a
// MissingFile with the same message.
template <typename F>
auto reading(const std::vector<std::string>& paths, F&& read) -> decltype(read()) {
    try {
        return read();
    } catch (const MissingFile&) {
        throw;
    } catch (const Error& e) {
        // The file the message names (it begins "<path>: "), else the first missing one.
        const std::string message = e.what();
        const std::string* missing = nullptr;
        for (const std::string& path : paths) {
            if (!file_is_missing(path)) continue;
            if (!missing || message.rfind(path + ":", 0) == 0) missing = &path;
        }
        if (missing) throw MissingFile(message, *missing);
        throw;
    }
}

// The style render() and Shot take: None (the default style), a Style, or a
// dict as Style(dict) takes it.
std::shared_ptr<Style> style_from(const py::object& style, const char* what);
// A dict as JSON text, numpy values as lists and numbers (style_bindings.cpp).
std::string dict_to_json(const py::dict& spec);

// toonkit.Frame: a rendered frame and, once read, its statistics as a dict
// (Frame.stats parses the --stats-json document once, not at every read).
// Made with the GIL released; the dict is only touched with it held.
struct PythonFrame : Frame {
    explicit PythonFrame(Frame&& frame) : Frame(std::move(frame)) {}
    ~PythonFrame() {
        if (!stats_dict) return;
        if (Py_IsInitialized()) {
            py::gil_scoped_acquire gil;
            stats_dict = py::object();
        } else {
            stats_dict.release();  // the interpreter is gone: nothing to release it to
        }
    }
    py::object stats_dict;
};

// Plugin parameter values to Python and back.
py::object param_to_python(const ParamValue& value);
py::dict params_to_dict(const Params& params);

// An exception raised by a Python plugin's function (or a bad value it
// returned) on its way through the C++ pipeline. The Python exception object
// waits in a table under `token` (touched only with the GIL held, since the
// C++ exception may travel without it); render() raises it again once the
// GIL is back, so the caller gets the original as __cause__.
class PythonPluginFailure : public Error {
public:
    PythonPluginFailure(const std::string& message, uint64_t token) : Error(message), m_token(token) {}
    uint64_t token() const { return m_token; }

private:
    uint64_t m_token;
};
// With the GIL held: keeps `exception` (an exception instance) for later.
uint64_t stash_python_exception(py::object exception);
// With the GIL held: sets the stashed exception as the current Python error
// and throws py::error_already_set.
[[noreturn]] void raise_stashed(const PythonPluginFailure& failure);

// A scene a render reads while the GIL is released must not change under it:
// while one does, Python's edits of that scene (its parts' setters, pose(),
// add_* and remove_*) raise toonkit.Error, and a render does not start on a
// scene pose() is rewriting. Counted with the GIL held, so no other lock is
// needed. Construct one, with the GIL, around the released render.
class SceneInUse {
public:
    explicit SceneInUse(const Scene& scene);  // raises toonkit.Error while pose() rewrites the scene
    ~SceneInUse();
    SceneInUse(const SceneInUse&) = delete;
    SceneInUse& operator=(const SceneInUse&) = delete;

private:
    const Scene* m_scene;
};
// Raises toonkit.Error naming `what` when a render is reading `scene`.
void check_editable(const Scene& scene, const std::string& what);
// Marks `scene` as being rewritten by pose() (GIL released), as SceneInUse
// marks a render: renders refuse to start on it meanwhile.
class SceneBeingPosed {
public:
    explicit SceneBeingPosed(const Scene& scene);  // raises toonkit.Error while a render reads it
    ~SceneBeingPosed();
    SceneBeingPosed(const SceneBeingPosed&) = delete;
    SceneBeingPosed& operator=(const SceneBeingPosed&) = delete;

private:
    const Scene* m_scene;
};

void bind_scene(py::module_& m);
void bind_style(py::module_& m);
void bind_render(py::module_& m);
void bind_plugins(py::module_& m);
void bind_compare(py::module_& m);

}  // namespace toonkit::python
