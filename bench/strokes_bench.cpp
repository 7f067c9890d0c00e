// bench_strokes: the compositor drawing a frame's lines as the plain line
// style (one set, one colour, round: the path every frame took before line
// sets) and as styled strokes of the same polylines, for issue 26 ("Drawing
// strokes" in docs/performance.md).
//
//   bench_strokes [--scene teapot|PATH] [--style default|PATH] [--size WxH] [--width PX]
//                 [--runs N] [--json OUT]
//
// The frame is rendered once (its lines, its image as the fill, its alpha as
// the coverage); then composite() alone is timed, the settings interleaved:
//   plain    the frame's strokes as the style made them (the default and
//            the grid's styles: one colour and width, round);
//   styled   the same strokes' points tapering from 0.5 to 2 --width,
//            the colour running along it, butt caps and miter joins;
//   alpha    styled, with alpha running 0.3 to 1 along each (a second set of
//            the same strokes at alpha 0.5 over it: two sets composited over).
#include "bench_util.h"

#include "toonkit/compositor.h"
#include "toonkit/loaders.h"
#include "toonkit/pipeline.h"
#include "toonkit/registry.h"
#include "toonkit/style.h"

#include <cstdio>
#include <sstream>
#include <string>

using namespace toonkit;
using namespace toonkit::bench;

namespace {

// The strokes' points as strokes that taper and change colour (and alpha,
// if `fade`) along their length.
LineSetStrokes styled(const std::vector<LineSetStrokes>& sets, float width, bool fade) {
    LineSetStrokes set;
    set.name = fade ? "alpha" : "styled";
    for (const LineSetStrokes& from : sets)
        for (const Stroke& line : from.strokes) {
            Stroke s;
            s.points = line.points;
            s.cap = StrokeCap::Butt;
            s.join = StrokeJoin::Miter;
            const size_t n = line.points.size();
            for (size_t i = 0; i < n; ++i) {
                const float t = n > 1 ? float(i) / float(n - 1) : 0.0f;
                s.width.push_back(width * (0.5f + 1.5f * t));
                s.color.push_back(Vec3(t, 0.2f, 1.0f - t));
                s.alpha.push_back(fade ? 0.3f + 0.7f * t : 1.0f);
            }
            set.strokes.push_back(std::move(s));
        }
    return set;
}

}  // namespace

int main(int argc, char** argv) {
    Args args(argc, argv,
              "bench_strokes [--scene teapot|PATH] [--style default|PATH] [--size WxH] [--width PX] [--runs N] "
              "[--json OUT]");
    const std::string scene_spec = args.value("--scene", "teapot");
    const std::string style_spec = args.value("--style", "default");
    const std::string size = args.value("--size", "1920x1080");
    const float width = std::stof(args.value("--width", "1.5"));
    const int runs = args.integer("--runs", 15);
    const std::string out_path = args.value("--json", "");
    args.finish();
    int w = 0, h = 0;
    {
        char x = 0;
        std::istringstream in(size);
        if (!(in >> w >> x >> h) || x != 'x') args.fail("--size: '" + size + "' is not WxH");
    }
    Json result;
    result["benchmark"] = "strokes";
    result["load_1min_at_start"] = load_average_1min();
    result["scene"] = scene_spec;
    result["width"] = w;
    result["height"] = h;
    result["line_width_px"] = width;
    try {
        Registry& registry = Registry::global();
        const Style style = style_spec == "default" ? Style::default_style(registry) : Style::load(style_spec, registry);
        const Scene scene = scene_spec == "teapot" ? make_teapot_scene() : load_scene(scene_spec);
        RenderOptions options;
        options.width = w;
        options.height = h;
        const Frame frame = render(scene, style, options, registry);
        Plane coverage(w, h);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) coverage.at(x, y) = frame.image.pixel(x, y)[3];
        size_t strokes = 0, points = 0;
        for (const LineSetStrokes& set : frame.strokes)
            for (const Stroke& s : set.strokes) {
                ++strokes;
                points += s.points.size();
            }
        result["strokes"] = strokes;
        result["points"] = points;

        const std::vector<LineSetStrokes>& plain = frame.strokes;
        const std::vector<LineSetStrokes> painted{styled(plain, width, false)};
        std::vector<LineSetStrokes> faded{styled(plain, width, true), styled(plain, width, false)};
        for (Stroke& s : faded[1].strokes) s.alpha.assign(s.points.size(), 0.5f);
        const std::pair<const char*, const std::vector<LineSetStrokes>*> settings[] = {
            {"plain", &plain}, {"styled", &painted}, {"alpha", &faded}};
        ImageRGBA out(w, h);
        auto run = [&](const std::vector<LineSetStrokes>& sets) {
            CompositeInput in;
            in.fill = &frame.image;
            in.coverage = &coverage;
            in.line_sets = &sets;
            in.background = style.background;
            composite(in, out);
        };
        for (const auto& s : settings) run(*s.second);  // warm-up
        std::vector<std::vector<double>> ms(3);
        for (int r = 0; r < runs; ++r)
            for (size_t k = 0; k < 3; ++k) {
                const size_t i = (k + size_t(r)) % 3;  // rotate the order
                const auto t0 = Clock::now();
                run(*settings[i].second);
                ms[i].push_back(ms_since(t0));
            }
        Json rows = Json::object();
        for (size_t i = 0; i < 3; ++i) {
            rows[settings[i].first] = summary(ms[i]);
            std::fprintf(stderr, "%-8s composite %8.3f ms (median of %d; %.2fx of plain), %zu strokes, %zu points\n",
                         settings[i].first, median(ms[i]), runs, median(ms[i]) / median(ms[0]), strokes, points);
        }
        result["composite"] = rows;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_strokes: %s\n", e.what());
        return 1;
    }
    result["load_1min_at_end"] = load_average_1min();
    emit(result, out_path);
    return 0;
}
