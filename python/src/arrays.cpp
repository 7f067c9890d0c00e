// Numpy views of toonkit's buffers, checks on arrays coming in, and
// parameter values as Python objects.
#include "bindings.h"

#include <sstream>

namespace toonkit::python {

namespace {

std::string shape_text(const std::vector<py::ssize_t>& shape, bool wildcards) {
    std::string s = "(";
    for (size_t i = 0; i < shape.size(); ++i) {
        if (i) s += ", ";
        s += (wildcards && shape[i] < 0) ? std::string(i == 0 ? "H" : i == 1 ? "W" : "N") : std::to_string(shape[i]);
    }
    return s + (shape.size() == 1 ? ",)" : ")");
}

bool shape_matches(const py::array& a, const std::vector<py::ssize_t>& shape) {
    if (a.ndim() != py::ssize_t(shape.size())) return false;
    for (size_t i = 0; i < shape.size(); ++i)
        if (shape[i] >= 0 && a.shape(py::ssize_t(i)) != shape[i]) return false;
    return true;
}

}  // namespace

py::array float_view(std::shared_ptr<PixelStorage> storage, float* data, std::vector<py::ssize_t> shape,
                     bool writable) {
    auto* holder = new std::shared_ptr<PixelStorage>(std::move(storage));
    py::capsule base(holder, [](void* p) { delete static_cast<std::shared_ptr<PixelStorage>*>(p); });
    py::array out(py::dtype::of<float>(), std::move(shape), data, base);
    if (!writable) py::detail::array_proxy(out.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
    return out;
}

py::array plane_view(const Plane& plane, bool writable) {
    // The view writes through storage the Plane shares; const here only
    // means "this Plane object is not changed".
    return float_view(plane.storage(), const_cast<float*>(plane.data()), {plane.height(), plane.width()}, writable);
}

py::array image_view(const ImageRGBA& image, bool writable) {
    return float_view(image.storage(), const_cast<float*>(image.data()), {image.height(), image.width(), 4},
                      writable);
}

std::string describe_object(py::handle object) {
    if (py::isinstance<py::array>(object)) {
        auto a = py::reinterpret_borrow<py::array>(object);
        std::vector<py::ssize_t> shape(a.shape(), a.shape() + a.ndim());
        std::string contiguity = (a.flags() & py::array::c_style) ? "" : "non-contiguous ";
        return "a " + contiguity + py::str(a.dtype()).cast<std::string>() + " array of shape " +
               shape_text(shape, false);
    }
    return "a " + py::str(py::type::handle_of(object).attr("__name__")).cast<std::string>();
}

py::array checked_float_array(py::handle object, const std::vector<std::vector<py::ssize_t>>& shapes,
                              const std::string& what) {
    bool ok = py::isinstance<py::array>(object);
    py::array a;
    if (ok) {
        a = py::reinterpret_borrow<py::array>(object);
        ok = a.dtype().is(py::dtype::of<float>()) && (a.flags() & py::array::c_style);
        bool shape_ok = false;
        for (const auto& s : shapes) shape_ok = shape_ok || shape_matches(a, s);
        ok = ok && shape_ok;
    }
    if (ok) return a;
    std::string expected;
    for (size_t i = 0; i < shapes.size(); ++i)
        expected += (i ? " or " : "") + shape_text(shapes[i], true);
    throw py::value_error(what + ": expected a C-contiguous float32 array of shape " + expected + ", got " +
                          describe_object(object));
}

py::object param_to_python(const ParamValue& value) {
    return std::visit(
        [](const auto& v) -> py::object {
            using T = std::decay_t<decltype(v)>;
            if constexpr (std::is_same_v<T, bool>) return py::bool_(v);
            else if constexpr (std::is_same_v<T, int64_t>) return py::int_(v);
            else if constexpr (std::is_same_v<T, double>) return py::float_(v);
            else if constexpr (std::is_same_v<T, std::string>) return py::str(v);
            else if constexpr (std::is_same_v<T, std::vector<double>>) return py::cast(v);
            else {
                py::list steps;
                for (const auto& s : v) {
                    py::list step;
                    step.append(s[0]);
                    step.append(s[1]);
                    steps.append(step);
                }
                return steps;
            }
        },
        value);
}

py::dict params_to_dict(const Params& params) {
    py::dict out;
    for (const auto& [name, value] : params.values()) out[py::str(name)] = param_to_python(value);
    return out;
}

}  // namespace toonkit::python
