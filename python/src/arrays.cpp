// Numpy views of toonkit's buffers, the conversion of arrays coming in, and
// parameter values as Python objects.
#include "bindings.h"

#include <optional>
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

namespace {

py::module_ numpy() { return py::module_::import("numpy"); }

bool is_number_dtype(const py::array& a) {
    const char kind = a.dtype().kind();
    return kind == 'b' || kind == 'i' || kind == 'u' || kind == 'f';
}

// The shape numpy.asarray gives `object`, or nothing when it gives no array
// of numbers (for messages).
std::optional<std::vector<py::ssize_t>> number_shape(py::handle object) {
    try {
        py::array a = numpy().attr("asarray")(object);
        if (!is_number_dtype(a)) return std::nullopt;
        return std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim());
    } catch (py::error_already_set&) {
        return std::nullopt;
    }
}

}  // namespace

std::string describe_object(py::handle object) {
    if (py::isinstance<py::array>(object)) {
        auto a = py::reinterpret_borrow<py::array>(object);
        std::vector<py::ssize_t> shape(a.shape(), a.shape() + a.ndim());
        std::string contiguity = (a.flags() & py::array::c_style) ? "" : "non-contiguous ";
        return "a " + contiguity + py::str(a.dtype()).cast<std::string>() + " array of shape " +
               shape_text(shape, false);
    }
    std::string text = "a " + py::str(py::type::handle_of(object).attr("__name__")).cast<std::string>();
    if (py::isinstance<py::list>(object) || py::isinstance<py::tuple>(object))
        if (auto shape = number_shape(object)) text += " of shape " + shape_text(*shape, false);
    return text;
}

py::array number_array(py::handle object, const std::string& what) {
    py::array a;
    if (py::isinstance<py::array>(object)) {
        a = py::reinterpret_borrow<py::array>(object);
    } else if (!object.is_none() && !PyUnicode_Check(object.ptr()) && !PyBytes_Check(object.ptr())) {
        try {
            a = numpy().attr("asarray")(object);
        } catch (py::error_already_set&) {
            // A ragged list, an object numpy cannot read: said below.
        }
    }
    if (!a || !is_number_dtype(a)) throw py::value_error(what + ", got " + describe_object(object));
    return a;
}

std::vector<double> numbers_from(py::handle object, size_t count, const std::string& what) {
    const std::string expected = what + "expected " + std::to_string(count) + " numbers";
    py::array a = number_array(object, expected);
    if (a.ndim() != 1 || size_t(a.shape(0)) != count) throw py::value_error(expected + ", got " + describe_object(object));
    auto d = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(a);
    std::vector<double> out(count);
    for (size_t i = 0; i < count; ++i) {
        out[i] = d.at(py::ssize_t(i));
        if (!std::isfinite(out[i]))
            throw py::value_error(what + "expected finite numbers, got " + py::repr(py::float_(out[i])).cast<std::string>());
    }
    return out;
}

py::array float_array(py::handle object, const std::vector<std::vector<py::ssize_t>>& shapes,
                      const std::string& what) {
    std::string expected;
    for (size_t i = 0; i < shapes.size(); ++i) expected += (i ? " or " : "") + shape_text(shapes[i], true);
    const std::string message = what + ": expected an array of numbers of shape " + expected;
    py::array a = number_array(object, message);
    bool shape_ok = false;
    for (const auto& s : shapes) shape_ok = shape_ok || shape_matches(a, s);
    if (!shape_ok) throw py::value_error(message + ", got " + describe_object(object));
    // The array itself when it is C-contiguous float32 already, else a copy.
    return py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(a);
}

py::dict stroke_to_dict(const Stroke& stroke) {
    const py::ssize_t n = py::ssize_t(stroke.points.size());
    py::array_t<float> points({n, py::ssize_t(2)}), width(n), color({n, py::ssize_t(3)}), alpha(n);
    auto p = points.mutable_unchecked<2>();
    auto w = width.mutable_unchecked<1>();
    auto c = color.mutable_unchecked<2>();
    auto a = alpha.mutable_unchecked<1>();
    for (py::ssize_t i = 0; i < n; ++i) {
        const size_t k = size_t(i);
        p(i, 0) = stroke.points[k].x;
        p(i, 1) = stroke.points[k].y;
        w(i) = stroke.width[k];
        for (py::ssize_t j = 0; j < 3; ++j) c(i, j) = stroke.color[k][int(j)];
        a(i) = stroke.alpha[k];
    }
    py::dict d;
    d["points"] = points;
    d["width"] = width;
    d["color"] = color;
    d["alpha"] = alpha;
    d["kind"] = stroke.kind;
    d["detector"] = stroke.detector;
    d["cap"] = to_string(stroke.cap);
    d["join"] = to_string(stroke.join);
    return d;
}

Stroke stroke_from_dict(py::handle object, const std::string& what) {
    if (!py::isinstance<py::dict>(object))
        throw py::value_error(what + ": expected a dict with 'points', 'width', 'color' and 'alpha', got " +
                              describe_object(object));
    const py::dict d = py::reinterpret_borrow<py::dict>(object);
    for (const char* key : {"points", "width", "color", "alpha"})
        if (!d.contains(key)) throw py::value_error(what + ": missing '" + key + "'");
    const py::array points = float_array(d["points"], {{-1, 2}}, what + ": 'points'");
    const py::ssize_t n = points.shape(0);
    const py::array width = float_array(d["width"], {{n}}, what + ": 'width'");
    const py::array color = float_array(d["color"], {{n, 3}}, what + ": 'color'");
    const py::array alpha = float_array(d["alpha"], {{n}}, what + ": 'alpha'");
    Stroke s;
    const float* pp = static_cast<const float*>(points.data());
    const float* wp = static_cast<const float*>(width.data());
    const float* cp = static_cast<const float*>(color.data());
    const float* ap = static_cast<const float*>(alpha.data());
    for (py::ssize_t i = 0; i < n; ++i) {
        s.points.push_back(Vec2(pp[2 * i], pp[2 * i + 1]));
        s.width.push_back(wp[i]);
        s.color.push_back(Vec3(cp[3 * i], cp[3 * i + 1], cp[3 * i + 2]));
        s.alpha.push_back(ap[i]);
    }
    if (d.contains("kind")) s.kind = py::str(d["kind"]).cast<std::string>();
    if (d.contains("detector")) s.detector = d["detector"].cast<int>();
    return s;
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
