// The C++ side of the Python-overhead measurement: a style (the default one,
// or a file) on the teapot, rendered N times at W x H through
// toonkit::render, timed around the call exactly as measure_overhead.py
// times toonkit.render.
//
//   toonkit_python_timing [WIDTH HEIGHT REPEATS [STYLE.json]]   -> median and mean ms per render
#include "toonkit/loaders.h"
#include "toonkit/pipeline.h"
#include "toonkit/registry.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

int main(int argc, char** argv) {
    const int width = argc > 1 ? std::atoi(argv[1]) : 1920;
    const int height = argc > 2 ? std::atoi(argv[2]) : 1080;
    const int repeats = argc > 3 ? std::atoi(argv[3]) : 10;
    toonkit::Registry& registry = toonkit::Registry::global();
    const toonkit::Scene scene = toonkit::make_teapot_scene();
    const toonkit::Style style =
        argc > 4 ? toonkit::Style::load(argv[4], registry) : toonkit::Style::default_style(registry);
    toonkit::RenderOptions options;
    options.width = width;
    options.height = height;
    toonkit::render(scene, style, options, registry);  // warm-up: plugins loaded, pages touched
    // Besides the wall time, the part of it outside the pipeline's own stage
    // timers (options check, set-up, the Frame handed back): on a loaded
    // machine the stages vary from run to run, this gap much less.
    std::vector<double> ms, gap;
    for (int i = 0; i < repeats; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        toonkit::Frame frame = toonkit::render(scene, style, options, registry);
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        double stages = 0.0;
        for (const auto& s : frame.stats.stage_ms) stages += s.second;
        gap.push_back(ms.back() - stages);
    }
    auto median = [](std::vector<double> v) {
        std::sort(v.begin(), v.end());
        return v[v.size() / 2];
    };
    double sum = 0.0;
    for (double v : ms) sum += v;
    std::printf("c++ render %dx%d: median %.2f ms, mean %.2f ms over %d; outside the stages: median %.3f ms\n",
                width, height, median(ms), sum / double(ms.size()), repeats, median(gap));
    return 0;
}
