// toonkit.compare(): docs/design.md's metrics on files, frames or numpy arrays.
#include "bindings.h"

#include "toonkit/compare.h"
#include "toonkit/image_io.h"
#include "toonkit/pipeline.h"

namespace toonkit::python {

namespace {

Plane plane_from(const float* src, int width, int height, int step, int offset) {
    Plane p(width, height);
    float* dst = p.data();
    for (size_t i = 0; i < p.size(); ++i) dst[i] = src[i * size_t(step) + size_t(offset)];
    return p;
}

// An array as named planes, by shape: (H, W, 4) and (H, W, 3) are R G B (A)
// (N.X N.Y N.Z for normals); (H, W) is Z for depth, grey (R = G = B)
// otherwise.
PlaneSet planes_from_array(const py::handle& object, CompareMode mode, const std::string& what) {
    py::array a = float_array(object, {{-1, -1}, {-1, -1, 3}, {-1, -1, 4}}, what);
    const int h = int(a.shape(0)), w = int(a.shape(1));
    const float* src = static_cast<const float*>(a.data());
    PlaneSet out;
    if (a.ndim() == 2) {
        if (mode == CompareMode::Depth) {
            out["Z"] = plane_from(src, w, h, 1, 0);
        } else {
            for (const char* c : {"R", "G", "B"}) out[c] = plane_from(src, w, h, 1, 0);
        }
        return out;
    }
    const int step = int(a.shape(2));
    const char* const rgba[] = {"R", "G", "B", "A"};
    const char* const normals[] = {"N.X", "N.Y", "N.Z"};
    if (mode == CompareMode::Normals && step == 3) {
        for (int k = 0; k < 3; ++k) out[normals[k]] = plane_from(src, w, h, step, k);
    } else {
        for (int k = 0; k < step; ++k) out[rgba[k]] = plane_from(src, w, h, step, k);
    }
    return out;
}

bool is_path(const py::handle& object) {
    return py::isinstance<py::str>(object) || py::hasattr(object, "__fspath__");
}

std::string path_of(const py::handle& object) {
    return py::module_::import("os").attr("fspath")(object).cast<std::string>();
}

PlaneSet planes_from(const py::handle& object, CompareMode mode, const std::string& what) {
    if (is_path(object)) {
        const std::string path = path_of(object);
        py::gil_scoped_release release;
        return reading({path}, [&] { return read_image_planes(path); });
    }
    if (py::isinstance<PythonFrame>(object)) {
        const Frame& frame = *object.cast<std::shared_ptr<PythonFrame>>();
        const ImageRGBA& img = frame.image;
        PlaneSet out;
        const char* const rgba[] = {"R", "G", "B", "A"};
        for (int k = 0; k < 4; ++k) out[rgba[k]] = plane_from(img.data(), img.width(), img.height(), 4, k);
        // The image's alpha (coverage and lines) is "A" here, as in the
        // written file; the G-buffer's A (coverage alone) does not replace it.
        for (const auto& [name, plane] : frame.aovs.planes()) out.emplace(name, plane);
        return out;
    }
    if (py::isinstance<py::dict>(object)) {
        PlaneSet out;
        py::ssize_t w = -1, h = -1;
        for (const auto& [key, value] : object.cast<py::dict>()) {
            const std::string name = key.cast<std::string>();
            py::array a = float_array(value, {{h, w}}, what + "['" + name + "']");
            h = a.shape(0);
            w = a.shape(1);
            out[name] = plane_from(static_cast<const float*>(a.data()), int(w), int(h), 1, 0);
        }
        return out;
    }
    if (py::isinstance<py::array>(object) || py::isinstance<py::list>(object) || py::isinstance<py::tuple>(object) ||
        py::hasattr(object, "__array__"))
        return planes_from_array(object, mode, what);
    throw py::type_error(what + ": expected a file path, a toonkit.Frame, a numpy array or a dict of (H, W) arrays, got " +
                         describe_object(object));
}

}  // namespace

void bind_compare(py::module_& m) {
    m.def(
        "compare",
        [](const py::object& a, const py::object& b, const std::string& mode, double tolerance, bool blender_axes) {
            CompareOptions options;
            options.mode = parse_compare_mode(mode);
            if (!(tolerance > 0.0)) throw py::value_error("tolerance: expected a distance > 0 in pixels");
            options.line_tolerance_px = tolerance;
            options.convert_blender_axes = blender_axes;
            if (is_path(a) && is_path(b)) {
                // Both files: exactly what `toonkit compare A B` computes.
                const std::string pa = path_of(a), pb = path_of(b);
                py::gil_scoped_release release;
                return reading({pa, pb}, [&] { return compare_files(pa, pb, options); });
            }
            PlaneSet ours = planes_from(a, options.mode, "compare: a");
            PlaneSet reference = planes_from(b, options.mode, "compare: b");
            py::gil_scoped_release release;
            return compare_images(ours, reference, options);
        },
        py::arg("a"), py::arg("b"), py::arg("mode") = "fill", py::arg("tolerance") = 1.5,
        py::arg("blender_axes") = true,
        "compare(a, b, mode='fill', tolerance=1.5, blender_axes=True) -> dict of metrics\n\n"
        "The metrics of `toonkit compare` (docs/design.md, 'Metrics') between `a` (ours) and `b`\n"
        "(the reference). Each is a file path (PNG, EXR, ...), a toonkit.Frame (its image and\n"
        "channels, like an AOV EXR: in 'lines' mode its edges.* masks give the line pixels), an\n"
        "array of numbers, converted to float32 ((H, W, 4) or (H, W, 3) linear colour, normals for\n"
        "mode='normals'; (H, W): depth for mode='depth', grey otherwise) or a dict of named (H, W)\n"
        "planes ('R', 'Z', 'N.X', 'Depth.V', ...). A missing file raises toonkit.MissingFileError.\n\n"
        "  mode          'fill', 'lines', 'normals' or 'depth'\n"
        "  tolerance     lines: distance in pixels that still counts as a match\n"
        "  blender_axes  normals: read Normal.X/Y/Z channels as Blender's Z-up world");
    // For toonkit.sweep (python/toonkit/__init__.py): the reference's size,
    // and its planes read once for the whole sweep, decoded exactly as
    // compare() decodes a path.
    m.def(
        "_read_image",
        [](const std::filesystem::path& path) {
            const std::string p = path.string();
            PlaneSet planes;
            {
                py::gil_scoped_release release;
                planes = reading({p}, [&] { return read_image_planes(p); });
            }
            py::dict out;
            for (const auto& [name, plane] : planes) out[py::str(name)] = plane_view(plane, false);
            return out;
        },
        py::arg("path"),
        "The image file as compare() reads it: a dict of named read-only (H, W) float32 planes\n"
        "(R G B A of a display file, decoded to linear; an EXR's channels by name).");
}

}  // namespace toonkit::python
