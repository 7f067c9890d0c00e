// bindings.h: what the translation units of the toonkit._toonkit module
// share: the glm <-> Python conversions, the numpy views of toonkit's buffers,
// the checks on arrays coming in, and one bind_* function per part.
//
// Conventions of the module (stated once, here):
//   - vectors (Vec2/3/4) go out as tuples of floats and come in as any
//     sequence of the right length (a list, a tuple, a numpy array); matrices
//     go out as (4, 4) float32 numpy arrays in the usual row-major reading
//     (m[row, col], translation in the last column) and come in the same way;
//   - buffers owned by toonkit (Plane, ImageRGBA) go out as numpy views
//     without a copy, whose base keeps the storage alive;
//   - file paths are taken as str or os.PathLike (std::filesystem::path);
//   - arrays coming in are checked (dtype, shape, C contiguity) and refused
//     with a ValueError that says what was expected.
#pragma once

#include "toonkit/error.h"
#include "toonkit/image.h"
#include "toonkit/math.h"
#include "toonkit/params.h"

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cmath>
#include <string>
#include <vector>

namespace py = pybind11;

namespace pybind11::detail {

// glm::vec<N, float> <-> a sequence of N finite numbers.
template <int N>
struct type_caster<glm::vec<N, float, glm::defaultp>> {
    using Vec = glm::vec<N, float, glm::defaultp>;
    PYBIND11_TYPE_CASTER(Vec, const_name("tuple[float, ...]"));

    bool load(handle src, bool) {
        if (!src || PyUnicode_Check(src.ptr()) || PyBytes_Check(src.ptr()) || !PySequence_Check(src.ptr()))
            return false;
        auto seq = reinterpret_borrow<sequence>(src);
        if (seq.size() != size_t(N))
            throw value_error("expected a sequence of " + std::to_string(N) + " numbers, got " +
                              std::to_string(seq.size()));
        for (int i = 0; i < N; ++i) {
            const double v = seq[size_t(i)].cast<double>();
            if (!std::isfinite(v)) throw value_error("expected finite numbers, got " + std::to_string(v));
            value[i] = float(v);
        }
        return true;
    }
    static handle cast(const Vec& v, return_value_policy, handle) {
        tuple t(N);
        for (int i = 0; i < N; ++i) t[size_t(i)] = float_(double(v[i]));
        return t.release();
    }
};

// glm::mat4 (column-major) <-> a (4, 4) array read as m[row, col].
template <>
struct type_caster<glm::mat4> {
    PYBIND11_TYPE_CASTER(glm::mat4, const_name("numpy.ndarray[float32[4, 4]]"));

    bool load(handle src, bool) {
        if (!src || PyUnicode_Check(src.ptr())) return false;
        auto arr = array_t<double, array::c_style | array::forcecast>::ensure(src);
        if (!arr) return false;
        if (arr.ndim() != 2 || arr.shape(0) != 4 || arr.shape(1) != 4)
            throw value_error("expected a 4x4 matrix");
        for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c) {
                const double v = arr.at(r, c);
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

// Checks that `object` is a C-contiguous float32 numpy array whose shape
// matches `shape` (-1: any size; several shapes: any of them) and returns it;
// otherwise throws py::value_error "<what>: expected ..., got ...".
py::array checked_float_array(py::handle object, const std::vector<std::vector<py::ssize_t>>& shapes,
                              const std::string& what);
// "a float64 array of shape (3, 4)", "a list", ...: for messages.
std::string describe_object(py::handle object);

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

void bind_scene(py::module_& m);
void bind_style(py::module_& m);
void bind_render(py::module_& m);
void bind_plugins(py::module_& m);
void bind_compare(py::module_& m);

}  // namespace toonkit::python
