// bench_filter_timing: times the edge kernels of filters.h on one float plane read
// from a raw file (row-major float32), and writes each result next to it, so
// sobel_vs_opencv.py can time OpenCV on the same buffer in the same run and
// compare the outputs.
//
//   bench_filter_timing IN.f32 WIDTH HEIGHT REPEATS OUT_PREFIX
//
// Prints one line per kernel: "<name> <median ms> <min ms>"; single thread.
#include "toonkit/filters.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

using namespace toonkit;

namespace {

void time_kernel(const char* name, int repeats, const std::function<void()>& run) {
    std::vector<double> ms;
    run();  // warm the caches and the scratch rows
    for (int i = 0; i < repeats; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        run();
        ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
    std::sort(ms.begin(), ms.end());
    std::printf("%s %.3f %.3f\n", name, ms[ms.size() / 2], ms.front());
}

void write_raw(const std::string& path, const Plane& p) {
    std::ofstream out(path, std::ios::binary);
    out.write(reinterpret_cast<const char*>(p.data()), std::streamsize(p.size() * sizeof(float)));
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 6) {
        std::fprintf(stderr, "usage: filter_timing IN.f32 WIDTH HEIGHT REPEATS OUT_PREFIX\n");
        return 2;
    }
    const int w = std::atoi(argv[2]), h = std::atoi(argv[3]), repeats = std::max(std::atoi(argv[4]), 1);
    const std::string prefix = argv[5];
    Plane src(w, h);
    std::ifstream in(argv[1], std::ios::binary);
    if (!in.read(reinterpret_cast<char*>(src.data()), std::streamsize(src.size() * sizeof(float)))) {
        std::fprintf(stderr, "filter_timing: %s: cannot read %dx%d floats\n", argv[1], w, h);
        return 1;
    }
    const Rect all{0, 0, w, h};
    Plane out(w, h);
    time_kernel("sobel3_l1", repeats, [&] { sobel(src, all, 3, GradientMagnitude::L1, out); });
    write_raw(prefix + "sobel3.f32", out);
    time_kernel("sobel5_l1", repeats, [&] { sobel(src, all, 5, GradientMagnitude::L1, out); });
    write_raw(prefix + "sobel5.f32", out);
    time_kernel("sobel3_l2", repeats, [&] { sobel(src, all, 3, GradientMagnitude::L2, out); });
    time_kernel("contour", repeats, [&] { contour(src, all, 0.2f, out); });
    return 0;
}
