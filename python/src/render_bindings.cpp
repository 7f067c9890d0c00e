// toonkit.render() and toonkit.Frame.
//
// render() releases the GIL for the whole render, so Python threads render
// at the same time; a Python plugin takes the GIL back only while its own
// function runs. A frame's image and channels are numpy views of its buffers.
#include "bindings.h"

#include "toonkit/image_io.h"
#include "toonkit/pipeline.h"
#include "toonkit/registry.h"
#include "toonkit/sequence.h"

#include "io/srgb8.h"

#include <algorithm>
#include <cstdio>

namespace toonkit::python {

namespace {

// A polyline's points as a new (N, 2) float32 array.
py::array_t<float> polyline_points(const Polyline& l) {
    py::array_t<float> pts({py::ssize_t(l.points.size()), py::ssize_t(2)});
    auto w = pts.mutable_unchecked<2>();
    for (size_t i = 0; i < l.points.size(); ++i) {
        w(py::ssize_t(i), 0) = l.points[i].x;
        w(py::ssize_t(i), 1) = l.points[i].y;
    }
    return pts;
}

using FramePtr = std::shared_ptr<PythonFrame>;

// The same document as `toonkit render --stats-json`, parsed at the first
// read and kept: a loop reading frame.stats[...] does not parse it again.
py::object stats_dict(PythonFrame& frame) {
    if (!frame.stats_dict) frame.stats_dict = py::module_::import("json").attr("loads")(frame.stats.to_json());
    return frame.stats_dict;
}

// Frame.to_srgb8: the codes Frame.write gives an 8-bit PNG (image_io.cpp's
// quantize: sRGB colour by the same table, a signed fill as 0.5 + 0.5 v,
// alpha never encoded; every code lround(value * 255)).
py::array srgb8_codes(const Frame& frame, bool alpha) {
    const ImageRGBA& image = frame.image;
    const int channels = alpha ? 4 : 3;
    py::array_t<uint8_t> out({py::ssize_t(image.height()), py::ssize_t(image.width()), py::ssize_t(channels)});
    uint8_t* dst = out.mutable_data();
    const float* src = image.data();
    const size_t pixels = size_t(image.width()) * size_t(image.height());
    const bool signed_fill = frame.signed_fill;
    {
        py::gil_scoped_release release;
        const Srgb8Table& srgb8 = Srgb8Table::get();
        const auto code = [](float v) { return uint8_t(double(v > 0.0f ? std::min(v, 1.0f) : 0.0f) * 255.0 + 0.5); };
        for (size_t p = 0; p < pixels; ++p) {
            const float* px = src + p * 4;
            uint8_t* o = dst + p * size_t(channels);
            for (int c = 0; c < 3; ++c) o[c] = signed_fill ? code(0.5f + 0.5f * px[c]) : srgb8(px[c]);
            if (alpha) o[3] = code(px[3]);
        }
    }
    return out;
}

std::string channel_list(const Frame& frame) {
    std::string names;
    for (const auto& [name, plane] : frame.aovs.planes()) names += (names.empty() ? "" : ", ") + name;
    return names;
}

py::array aov_view(const Frame& frame, const std::string& name) {
    if (!frame.aovs.has(name)) {
        std::string hint;
        if (is_channel_group(name)) {
            hint = " ('" + name + "' is a group; its channels are";
            for (const auto& c : channels_of(name)) hint += " " + c;
            hint += ")";
        }
        throw py::key_error("no channel '" + name + "' in this frame" + hint + "; channels: " + channel_list(frame) +
                            " (render(..., aovs=True) rasterizes every channel)");
    }
    return plane_view(frame.aovs.plane(name), true);
}

// `aovs` as render() takes it. Every group means every group but motion for
// a still (it has none: 0 everywhere), and all of them in a shot.
ChannelSet aov_groups(const py::object& aovs, bool shot) {
    ChannelSet groups;
    if (aovs.is_none() || (py::isinstance<py::bool_>(aovs) && !aovs.cast<bool>())) return groups;
    if ((py::isinstance<py::bool_>(aovs) && aovs.cast<bool>()) ||
        (py::isinstance<py::str>(aovs) && aovs.cast<std::string>() == "all")) {
        return all_aov_groups(shot);
    }
    if (py::isinstance<py::str>(aovs))
        throw py::value_error("aovs: expected True, 'all' or a list of channel groups, got '" +
                              aovs.cast<std::string>() + "'");
    for (const auto& g : aovs.cast<std::vector<std::string>>()) groups.insert(g);
    return groups;
}

std::string camera_name(const Scene& scene, const py::object& camera) {
    if (camera.is_none()) return "";
    if (py::isinstance<py::str>(camera)) return camera.cast<std::string>();
    if (!py::isinstance(camera, py::module_::import("toonkit._toonkit").attr("Camera")))
        throw py::type_error("camera: expected a camera name or a toonkit.Camera, got " + describe_object(camera));
    const std::string name = camera.attr("name").cast<std::string>();
    size_t same = 0;
    for (const auto& c : scene.cameras) same += c.name == name ? 1 : 0;
    if (same != 1)
        throw py::value_error("camera: the scene has " + std::to_string(same) + " cameras named '" + name +
                              "'; render picks cameras by name, so give this one a unique name");
    return name;
}

void bind_frame(py::module_& m) {
    py::class_<PythonFrame, FramePtr> f(m, "Frame",
                                  "The result of render(): the image, the G-buffer channels (AOVs), the\n"
                                  "object-space lines and the statistics. `image` and `aov()` are numpy views\n"
                                  "of the frame's buffers: no copy, and writing to them changes the frame.");
    f.def_property_readonly("width", [](const PythonFrame& fr) { return fr.image.width(); }, "Width in pixels.");
    f.def_property_readonly("height", [](const PythonFrame& fr) { return fr.image.height(); }, "Height in pixels.");
    f.def_property_readonly(
        "signed_fill", [](const PythonFrame& fr) { return fr.signed_fill; },
        "True when the shader's fill is signed (a normal map in [-1, 1]): write() then stores\n"
        "0.5 + 0.5 v in a PNG, as the command line does.");
    f.def_property_readonly(
        "image", [](const PythonFrame& fr) { return image_view(fr.image, true); },
        "(H, W, 4) float32 linear RGBA, a view of the frame's image (no copy).");
    f.def(
        "aov", [](const PythonFrame& fr, const std::string& name) { return aov_view(fr, name); }, py::arg("name"),
          "aov(name) -> (H, W) float32 view of one channel: 'Z', 'N.X', 'albedo.R', 'id.object',\n"
          "'A', 'edges.0_sobel', ... (see `channels`). Raises KeyError for a channel the\n"
          "frame does not have.");
    f.def_property_readonly(
        "channels",
        [](const PythonFrame& fr) {
            std::vector<std::string> names;
            for (const auto& [name, plane] : fr.aovs.planes()) names.push_back(name);
            return names;
        },
        "Names of the channels this frame holds (only what the style read, plus the\n"
        "groups asked for with render(aovs=...)), and the edge masks 'edges.<i>_<plugin>'.");
    f.def_property_readonly(
        "aovs",
        [](const PythonFrame& fr) {
            py::dict out;
            for (const auto& [name, plane] : fr.aovs.planes()) out[py::str(name)] = plane_view(plane, true);
            return out;
        },
        "Every channel as a dict of (H, W) views.");
    f.def_property_readonly(
        "lines",
        [](const PythonFrame& fr) {
            py::list out;
            for (const auto& l : fr.lines) {
                py::dict d;
                d["kind"] = l.kind;
                d["detector"] = l.detector;
                d["points"] = polyline_points(l);
                out.append(d);
            }
            return out;
        },
        "Every detector's lines: a list of {'kind', 'detector', 'points'}: 'kind' says what\n"
        "made them ('silhouette', 'crease', ... for object-space lines, 'sobel:Nv' and the like\n"
        "for an image-space detector's centre lines), 'detector' is the detector's index in the\n"
        "style's edges, 'points' an (N, 2) float32 array in output pixel coordinates (x right,\n"
        "y down, pixel centres at +0.5): the polylines the image's lines and the SVG are drawn\n"
        "from.");
    f.def_property_readonly(
        "strokes",
        [](const PythonFrame& fr) {
            py::list out;
            for (const LineSetStrokes& set : fr.strokes) {
                py::list strokes;
                for (const Stroke& s : set.strokes) strokes.append(stroke_to_dict(s));
                py::dict d;
                d["name"] = set.name;
                d["strokes"] = strokes;
                out.append(d);
            }
            return out;
        },
        "What each line set drew, in the style's order: a list of {'name', 'strokes'}, each\n"
        "stroke a dict {'points': (N, 2), 'width': (N,), 'color': (N, 3) linear, 'alpha': (N,)\n"
        "float32 arrays, 'kind', 'detector', 'cap', 'join'} in output pixels (x right, y down,\n"
        "pixel centres at +0.5): the geometry the image's lines and the SVG are drawn from. New\n"
        "arrays at each read.");
    f.def_property_readonly(
        "lines_by_detector",
        [](const PythonFrame& fr) {
            py::dict out;
            for (const auto& l : fr.lines) {
                py::int_ key(l.detector);
                if (!out.contains(key)) out[key] = py::list();
                out[key].cast<py::list>().append(polyline_points(l));
            }
            return out;
        },
        "The lines' points grouped by detector: {index in the style's edges: [(N, 2) float32\n"
        "array, ...]}; detectors that drew no line are absent.");
    f.def_property_readonly(
        "stats", [](PythonFrame& fr) { return stats_dict(fr); },
        "What the render did, as `toonkit render --stats-json` prints it: {'stage_ms': {stage:\n"
        "ms}, 'counters': {name: n}, 'skips': [{'what', 'why'}], 'graph': [{'name', 'reads',\n"
        "'writes', 'ran', 'skipped_because'}]}. Parsed at the first read; every read returns that\n"
        "same dict.");
    f.def(
        "to_srgb8", [](const PythonFrame& fr, bool alpha) { return srgb8_codes(fr, alpha); }, py::arg("alpha") = true,
          "to_srgb8(alpha=True) -> (H, W, 4) uint8 array (a new one): display-ready pixels, the\n"
          "codes write() puts in an 8-bit PNG. Colour is sRGB-encoded (`image` is linear), or\n"
          "0.5 + 0.5 v for a signed fill; alpha is coverage, not encoded; alpha=False: (H, W, 3).");
    f.def(
        "write",
        [](const PythonFrame& fr, const std::filesystem::path& path, int bits, int png_compression, int jpeg_quality) {
            WriteOptions options;
            options.bits = bits;
            options.png_compression = png_compression;
            options.jpeg_quality = jpeg_quality;
            if (const std::string problem = write_options_problem(options); !problem.empty())
                throw py::value_error(problem);
            options.signed_values = fr.signed_fill;  // as `toonkit render -o` writes it
            py::gil_scoped_release release;
            write_image(path.string(), fr.image, options);
        },
        py::arg("path"), py::arg("bits") = WriteOptions{}.bits, py::arg("png_compression") = WriteOptions{}.png_compression,
        py::arg("jpeg_quality") = WriteOptions{}.jpeg_quality,
        "Writes the image: .png .tif .jpg (sRGB-encoded) or .exr (linear float), atomically;\n"
        "a signed fill (see `signed_fill`) as the command line writes it.");
    f.def(
        "write_aovs",
        [](const PythonFrame& fr, const std::filesystem::path& path, const py::object& channels) {
            std::vector<std::pair<std::string, const Plane*>> out;
            if (channels.is_none()) {
                out = aov_channels(fr);  // the command line's (--aovs)
            } else {
                for (const auto& name : channels.cast<std::vector<std::string>>()) {
                    aov_view(fr, name);  // raises KeyError naming the channels there are
                    out.push_back({name, &fr.aovs.plane(name)});
                }
            }
            py::gil_scoped_release release;
            write_exr(path.string(), out);
        },
        py::arg("path"), py::arg("channels") = py::none(),
        "Writes channels to a float EXR (all of them, as `toonkit render --aovs` does, or the\n"
        "names given).");
    f.def("__repr__", [](const PythonFrame& fr) {
        double total = 0.0;
        for (const auto& s : fr.stats.stage_ms) total += s.second;
        char ms[32];
        std::snprintf(ms, sizeof ms, "%.1f ms", total);
        return "<toonkit.Frame " + std::to_string(fr.image.width()) + "x" + std::to_string(fr.image.height()) +
               ", channels: " + channel_list(fr) + ", " + std::to_string(fr.lines.size()) + " lines, " + ms + ">";
    });
}

RenderOptions render_options(const Scene& scene, int width, int height, int ssaa, const py::object& camera,
                             int threads, const py::object& aovs, bool shot) {
    RenderOptions options;
    options.width = width;
    options.height = height;
    options.ssaa = ssaa;
    options.camera = camera_name(scene, camera);
    options.threads = threads;
    options.extra_groups = aov_groups(aovs, shot);
    return options;
}

// A render with the GIL released; a Python plugin's failure is raised as the
// exception it stashed.
template <typename F>
FramePtr render_released(F&& render_frame) {
    try {
        py::gil_scoped_release release;
        return std::make_shared<PythonFrame>(render_frame());
    } catch (const PythonPluginFailure& failure) {
        raise_stashed(failure);  // the GIL is back: `release` is gone
    }
}

// toonkit.render_sequence's engine (toonkit/sequence.h's Shot).
void bind_shot(py::module_& m) {
    py::class_<Shot, std::shared_ptr<Shot>>(m, "_Shot")
        .def(py::init([](const std::shared_ptr<Scene>& scene, double fps, const std::string& animation, int width,
                         int height, int ssaa, const py::object& camera, int threads, const py::object& aovs) {
                 if (!scene) throw py::type_error("render_sequence: scene is None");
                 if (!(fps > 0.0)) throw py::value_error("fps: expected a positive number, got " + std::to_string(fps));
                 const SceneInUse reading(*scene);  // the shot copies it: not while pose() rewrites it
                 return std::make_shared<Shot>(*scene, shot_animations(*scene, animation), fps,
                                               render_options(*scene, width, height, ssaa, camera, threads, aovs, true));
             }),
             py::arg("scene"), py::arg("fps"), py::arg("animation"), py::arg("width") = 640, py::arg("height") = 480,
             py::arg("ssaa") = 1, py::arg("camera") = py::none(), py::arg("threads") = 0,
             py::arg("aovs") = py::none())
        .def(
            "render",
            [](Shot& shot, int number, const py::object& style) {
                const std::shared_ptr<Style> used = style_from(style, "render_sequence: style");
                return render_released([&] { return shot.render(number, *used, Registry::global()); });
            },
            py::arg("number"), py::arg("style") = py::none());
}

}  // namespace

void bind_render(py::module_& m) {
    bind_frame(m);
    bind_shot(m);
    m.def(
        "render",
        [](const std::shared_ptr<Scene>& scene, const py::object& style, int width, int height, int ssaa,
            const py::object& camera, int threads, const py::object& aovs) {
            if (!scene) throw py::type_error("render: scene is None");
            const RenderOptions options = render_options(*scene, width, height, ssaa, camera, threads, aovs, false);
            const std::shared_ptr<Style> used = style_from(style, "render: style");
            // Python's edits of the scene are refused while the GIL is released.
            const SceneInUse reading(*scene);
            return render_released([&] { return render(*scene, *used, options, Registry::global()); });
        },
        py::arg("scene"), py::arg("style") = py::none(), py::arg("width") = 640, py::arg("height") = 480,
        py::arg("ssaa") = 1, py::arg("camera") = py::none(), py::arg("threads") = 0, py::arg("aovs") = py::none(),
        "render(scene, style=None, width=640, height=480, ssaa=1, camera=None, threads=0, aovs=None) -> Frame\n\n"
        "Renders `scene` with `style` to a width x height frame: a toonkit.Style, a dict as\n"
        "Style(dict) takes it, or None for the default cel style.\n\n"
        "  ssaa     supersampling factor per axis, 1..8 (plugins run at the supersampled size)\n"
        "  camera   a camera name or a toonkit.Camera of the scene; None: its first camera\n"
        "           (or one framing the scene)\n"
        "  threads  worker threads; 0: all cores\n"
        "  aovs     extra channel groups to rasterize for Frame.aov(): True or 'all' for every\n"
        "           group but motion (a still has none; render_sequence gives it), or a list\n"
        "           such as ['N', 'uv']; by default only what the style reads\n\n"
        "The GIL is released while rendering, so several threads can render at once; while\n"
        "one renders a scene, edits of that scene from Python raise toonkit.Error.\n"
        "Raises toonkit.Error with the command line's message (bad options, unknown camera,\n"
        "a failing plugin named); toonkit.PluginError when a Python plugin's function\n"
        "raised (the original exception is its __cause__); ValueError when a Python plugin\n"
        "returned a wrong array.");
}

}  // namespace toonkit::python
