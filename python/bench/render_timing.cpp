// The C++ side of the Python-overhead measurement: the default style on the
// teapot, rendered N times at W x H through toonkit::render, timed around the
// call exactly as tests/python/measure_overhead.py times toonkit.render.
//
//   toonkit_python_timing [WIDTH HEIGHT REPEATS]   -> median and mean ms per render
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
    const toonkit::Style style = toonkit::Style::default_style(registry);
    toonkit::RenderOptions options;
    options.width = width;
    options.height = height;
    toonkit::render(scene, style, options, registry);  // warm-up: plugins loaded, pages touched
    std::vector<double> ms;
    for (int i = 0; i < repeats; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        toonkit::Frame frame = toonkit::render(scene, style, options, registry);
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    std::vector<double> sorted = ms;
    std::sort(sorted.begin(), sorted.end());
    double sum = 0.0;
    for (double v : ms) sum += v;
    std::printf("c++ render %dx%d: median %.2f ms, mean %.2f ms over %d\n", width, height,
                sorted[sorted.size() / 2], sum / double(ms.size()), repeats);
    return 0;
}
