// The `toonkit` command: render, shot, plugins, style, compare.
//
// Every failure is one line (or, for a style with several problems, one line
// per problem) on stderr, naming the file and the place in it, and exit
// code 1; usage errors exit 2. Outputs are written atomically, after the
// whole frame has rendered, so a failed run leaves no half-written file.
#include "commands.h"

#include "toonkit/error.h"

#include <CLI/CLI.hpp>

#include <iostream>

namespace {

// The options of toonkit::cli::ClusterArgs, one definition for `render` and `shot`.
void add_cluster_options(CLI::App* app, toonkit::cli::ClusterArgs& a, const char* scheduler_help) {
    app->add_option("--scheduler", a.scheduler, scheduler_help);
    app->add_option("--scheduler-timeout", a.scheduler_timeout, "Seconds to wait for the scheduler")
        ->capture_default_str();
    app->add_option("--tls-ca-file", a.tls_ca_file, "tls:// scheduler: the CA certificate (PEM) the cluster's are signed by");
    app->add_option("--tls-cert", a.tls_cert, "tls:// scheduler: this client's certificate (PEM)");
    app->add_option("--tls-key", a.tls_key, "tls:// scheduler: its private key (PEM), unless --tls-cert holds it");
    app->add_option("--max-tries", a.max_tries, "Attempts of a failing frame, each on another worker")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    app->add_option("--frame-timeout", a.frame_timeout,
                    "Seconds a frame may take on a worker before it is retried elsewhere (default: no limit)")
        ->check(CLI::PositiveNumber);
    app->add_option("--write-on", a.write_on,
                    "Who writes the frames: workers (to the output folder they share; the default) or client "
                    "(the workers send the bytes back: workers that share no disk)")
        ->check(CLI::IsMember({"workers", "client"}));
    CLI::Option* bar = app->add_flag("--progress", a.progress,
                                     "A progress bar on stderr (the default when stderr is a terminal, unless --quiet)");
    app->add_flag("--no-progress", a.no_progress, "No progress bar")->excludes(bar);
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"toonkit: cel-shaded (toon) rendering of 3D scenes"};
    app.require_subcommand(1);
    app.set_version_flag("--version", std::string("toonkit ") + TOONKIT_VERSION_STRING);

    toonkit::cli::RenderArgs render;
    CLI::App* r = app.add_subcommand("render", "Render a scene (the built-in teapot when none is given)");
    r->add_option("scene", render.scene, "Scene file: .gltf .glb .ply .obj .stl (default: the built-in teapot)");
    r->add_option("--style", render.style, "Style file (JSON); default: the built-in cel style");
    r->add_option("--up", render.up, "A bare mesh's up axis: y, or z (Blender's PLY and STL exports)")
        ->capture_default_str();
    r->add_option("--scale", render.scale, "A bare mesh's uniform scale")->capture_default_str();
    r->add_option("-o,--output", render.output,
                  "Image to write: .png .tif .jpg .exr (default: toonkit.png, or none when --aovs or --svg is given)");
    r->add_option("--width", render.width, "Image width in pixels")->capture_default_str();
    r->add_option("--height", render.height, "Image height in pixels")->capture_default_str();
    r->add_option("--ssaa", render.ssaa, "Supersampling factor per axis, 1..8")->capture_default_str();
    r->add_option("--camera", render.camera,
                  "Camera: its name or its glTF node's (Blender's camera object); default: the scene's first");
    r->add_option("--aovs", render.aovs, "Also write every G-buffer channel and edge mask to this EXR");
    r->add_option("--svg", render.svg, "Also write the object-space lines as SVG polylines");
    r->add_option("--threads", render.threads, "Worker threads (0: all cores)")->capture_default_str();
    r->add_option("--plugin", render.plugins, "Load a plugin library by path (repeatable)");
    r->add_option("--png-bits", render.png_bits, "PNG/TIFF bit depth, 8 or 16")->capture_default_str();
    r->add_option("--png-compression", render.png_compression, "PNG zlib level, 0 (fastest) to 9 (smallest)")
        ->capture_default_str();
    std::string one_frame;
    r->add_option("--frames", render.frames,
                  "Render a shot: frames A-B[:STEP] (Blender's numbers; frame N at N/fps s), one file a frame "
                  "through a # run in -o, --aovs, --svg (f_####.png)");
    r->add_option("--frame", one_frame, "Render one frame of the animation (Blender's number)")->excludes("--frames");
    r->add_option("--fps", render.fps, "Frames a second of the shot's timeline")->capture_default_str();
    r->add_option("--animation", render.animation, "Play this animation (name or index; default: all of them together)");
    r->add_option("--video", render.video, "Also encode the shot's frames with ffmpeg: .mp4 or .gif");
    r->add_flag("--quiet", render.quiet, "No progress line while a shot renders");
    add_cluster_options(r, render.cluster,
                        "Render the shot's frames on this Dask scheduler (tcp://HOST:PORT, tls://HOST:PORT) through "
                        "the Python package (toonkit.distributed); needs --frames and a scene file the workers can "
                        "read");
    r->add_option("--chunk", render.chunk, "--scheduler: frames per task (default: from the measured frame time)")
        ->check(CLI::PositiveNumber);
    r->add_option("--priority", render.priority,
                  "--scheduler: Dask's priority of the shot's frames (higher first, against other shots)")
        ->capture_default_str();
    r->add_flag("--stats", render.stats, "Print the time of each stage, counters and skips");
    r->add_flag("--explain", render.explain, "Print the pass graph that ran and why passes were skipped");
    r->add_flag("--stats-json", render.stats_json, "Print the statistics as JSON");

    toonkit::cli::ShotArgs shot;
    CLI::App* sh = app.add_subcommand(
        "shot", "Render the shots of a shot file (JSON: scene, style, frames, outputs, overrides) on Dask");
    sh->add_option("shot_file", shot.shot_file, "Shot file (docs/design.md, \"Distributed shots\")")->required();
    add_cluster_options(sh, shot.cluster,
                        "A Dask scheduler (tcp://HOST:PORT, tls://HOST:PORT); default: an embedded cluster of local "
                        "worker processes");
    sh->add_flag("--quiet", shot.quiet, "Print only failures");

    toonkit::cli::PluginsArgs plugins;
    CLI::App* p = app.add_subcommand("plugins", "List the plugins found, with their parameters");
    p->add_flag("--json", plugins.json, "Machine-readable output");
    p->add_option("--plugin", plugins.plugins, "Load a plugin library by path (repeatable)");

    toonkit::cli::StyleArgs style;
    CLI::App* s = app.add_subcommand(
        "style", "Print a style with every parameter filled in (the default style without a file)");
    s->add_option("style", style.style, "Style file (JSON) to print as toonkit reads it");
    s->add_flag("--default", style.default_style, "Print the default style, the one `render` uses without --style")
        ->excludes("style");
    s->add_option("--plugin", style.plugins, "Load a plugin library by path (repeatable)");

    toonkit::cli::CompareArgs compare;
    CLI::App* c = app.add_subcommand("compare", "Compare an image with a reference (metrics of docs/design.md)");
    c->add_option("a", compare.a, "Our image (PNG or EXR); temporal: our frames, a pattern (lines_####.png)")
        ->required();
    c->add_option("b", compare.b, "Reference image; temporal: the reference's frames (optional)");
    c->add_option("--mode", compare.mode, "fill | lines | normals | depth | motion | temporal")
        ->check(CLI::IsMember({"fill", "lines", "normals", "depth", "motion", "temporal"}))
        ->capture_default_str();
    c->add_flag("--json", compare.json, "Machine-readable output");
    c->add_option("--report", compare.report, "Write a page with both images and their difference here");
    c->add_option("--tolerance", compare.tolerance,
                  "Lines: distance in pixels that still counts as a match (default 1.5; temporal: 1)");
    c->add_option("--twin", compare.twin,
                  "Lines: our render without lines (the style with no edges); our lines are then their coverage "
                  "over the fill, found from the difference");
    c->add_option("--reference-twin", compare.reference_twin, "Lines: the reference render without lines");
    c->add_option("--line-color", compare.line_color,
                  "Lines with a twin: the lines' colour, linear R,G,B as the style's lines.color (default 0,0,0)")
        ->delimiter(',')
        ->expected(3);
    c->add_option("--aovs", compare.aovs, "Temporal: the frames' AOVs with motion (render --frames ... --aovs)");
    c->add_option("--reference-aovs", compare.reference_aovs, "Temporal: the reference's AOVs (default: --aovs)");
    c->add_option("--frames", compare.frames, "Temporal: the frames to compare, e.g. 1-48");
    c->add_option("--bands", compare.bands,
                  "Temporal: measure band flicker of fills instead of line flicker, with this style's toon ramp");

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        // --help and --version are "errors" that exit 0; every real usage
        // error exits 2, whatever CLI11's own code for it.
        return app.exit(e) == 0 ? 0 : 2;
    }
    if (!one_frame.empty()) {
        render.frames = one_frame;
        render.frames_flag = "--frame";
    }
    try {
        if (*r) return toonkit::cli::run_render(render);
        if (*sh) toonkit::cli::run_shot(shot);
        if (*p) return toonkit::cli::run_plugins(plugins);
        if (*s) return toonkit::cli::run_style(style);
        if (*c) {
            compare.tolerance_given = c->count("--tolerance") > 0;
            return toonkit::cli::run_compare(compare);
        }
    } catch (const toonkit::Error& e) {
        std::cerr << "toonkit: " << e.what() << "\n";
        return 1;
    } catch (const std::exception& e) {
        std::cerr << "toonkit: internal error: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
