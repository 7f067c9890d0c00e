// The subcommands of the `toonkit` command, one file each.
#pragma once

#include "toonkit/image_io.h"

#include <string>
#include <vector>

namespace toonkit::cli {

// What `render --scheduler` and `shot` pass through to the Python package
// (toonkit.distributed: main, shot_main): the scheduler (empty: an embedded
// cluster), its TLS files, and how failures, time limits, progress and the
// outputs are handled. 0 or empty: toonkit.distributed's default.
struct ClusterArgs {
    std::string scheduler, tls_ca_file, tls_cert, tls_key, write_on;
    double scheduler_timeout = 10.0, frame_timeout = 0.0;
    int max_tries = 3;
    bool progress = false, no_progress = false;
};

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
    // package (toonkit.distributed.main), in tasks of --chunk frames (0: from a
    // probe), at Dask's --priority.
    ClusterArgs cluster;
    int chunk = 0, priority = 0;
};
int run_render(const RenderArgs& args);

// `toonkit shot SHOT.json`: the shots of a shot file, through the Python package
// (toonkit.distributed.shot_main) on --scheduler, or on an embedded Dask cluster.
struct ShotArgs {
    std::string shot_file;
    ClusterArgs cluster;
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
