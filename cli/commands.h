// The subcommands of the `toonkit` command, one file each.
#pragma once

#include "toonkit/image_io.h"

#include <string>
#include <vector>

namespace toonkit::cli {

struct RenderArgs {
    // `output` empty: toonkit.png, unless --aovs or --svg is given; then
    // only those are written.
    std::string scene, style, output, camera, aovs, svg;
    std::string up = "y";  // a bare mesh's up axis (--up)
    double scale = 1.0;    // and its scale (--scale)
    // A shot: the frame range (--frames, or --frame N as "N"), the flag it
    // came from (for messages), its rate, the animation (empty: all of
    // them) and the preview video.
    std::string frames, frames_flag = "--frames", animation, video;
    double fps = 24.0;
    bool quiet = false;
    int width = 640, height = 480, ssaa = 1, threads = 0, png_bits = 8;
    int png_compression = WriteOptions{}.png_compression;
    std::vector<std::string> plugins;
    bool stats = false, explain = false, stats_json = false;
    // --scheduler: the shot goes to that Dask scheduler through the Python
    // package (toonkit.distributed.main); --scheduler-timeout: seconds to connect.
    std::string scheduler;
    double scheduler_timeout = 10.0;
};
int run_render(const RenderArgs& args);

// `toonkit shot SHOT.json`: the shots of a shot file, through the Python package
// (toonkit.distributed.shot_main) on --scheduler, or on an embedded Dask cluster.
struct ShotArgs {
    std::string shot_file, scheduler;
    double scheduler_timeout = 10.0;
    int max_tries = 3;
    bool quiet = false;
};
[[noreturn]] void run_shot(const ShotArgs& args);

struct PluginsArgs {
    bool json = false;
    std::vector<std::string> plugins;
};
int run_plugins(const PluginsArgs& args);

struct StyleArgs {
    std::string style;  // empty: the default style
    bool default_style = false;  // --default, said outright
    std::vector<std::string> plugins;
};
int run_style(const StyleArgs& args);

struct CompareArgs {
    std::string a, b, mode = "fill", report;
    bool json = false;
    double tolerance = 1.5;
    bool tolerance_given = false;
    // --mode lines: the renders without lines, and the lines' colour
    std::string twin, reference_twin;
    std::vector<float> line_color;
    // --mode temporal
    std::string aovs, reference_aovs, frames, bands;
};
int run_compare(const CompareArgs& args);

}  // namespace toonkit::cli
