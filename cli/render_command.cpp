// `toonkit render`.
#include "commands.h"

#include "toonkit/animation.h"
#include "toonkit/compositor.h"
#include "toonkit/error.h"
#include "toonkit/image_io.h"
#include "toonkit/loaders.h"
#include "toonkit/pipeline.h"
#include "toonkit/registry.h"
#include "toonkit/sequence.h"
#include "toonkit/svg.h"

#include <tbb/global_control.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <iomanip>
#include <iostream>
#include <optional>
#include <sstream>

namespace toonkit::cli {

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

// The files one frame writes: -o, --aovs and --svg with the frame number in
// their last run of '#'.
struct FramePaths {
    std::string image, aovs, svg;
};

FramePaths paths_of(const RenderArgs& args, int frame) {
    return {args.output.empty() ? "" : frame_path(args.output, frame),
            args.aovs.empty() ? "" : frame_path(args.aovs, frame), args.svg.empty() ? "" : frame_path(args.svg, frame)};
}

void write_frame(const Frame& frame, const FramePaths& paths, WriteOptions options, const RenderArgs& args) {
    options.signed_values = frame.signed_fill;
    if (!paths.image.empty()) write_image(paths.image, frame.image, options);
    if (!paths.aovs.empty()) write_exr(paths.aovs, aov_channels(frame));
    if (!paths.svg.empty()) write_svg(paths.svg, frame.strokes, args.width, args.height);
}

void print_stats(const RenderArgs& args, Frame& frame, std::optional<int> number) {
    if (args.stats) {
        if (number) std::cout << "frame " << *number << "\n";
        std::cout << frame.stats.format_table();
    }
    if (args.explain) std::cout << frame.stats.format_graph();
    if (args.stats_json) {
        // One JSON object per line; a shot's carry their frame number.
        std::string json = frame.stats.to_json(number ? -1 : 2);
        if (number && json.size() > 1 && json[0] == '{')
            json = "{\"frame\": " + std::to_string(*number) + (json[1] == '}' ? "" : ", ") + json.substr(1);
        std::cout << json << "\n";
    }
}

std::string clock_text(double seconds) {
    const long s = long(std::lround(seconds));
    char text[32];
    std::snprintf(text, sizeof text, "%ld:%02ld", s / 60, s % 60);
    return text;
}

double median(std::vector<double> values) {
    if (values.empty()) return 0.0;
    std::sort(values.begin(), values.end());
    const size_t n = values.size();
    return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

// The command's path for `name`, or empty when none is on PATH.
std::string find_program(const std::string& name) {
    const char* path = std::getenv("PATH");
    std::stringstream dirs(path ? path : "");
    for (std::string dir; std::getline(dirs, dir, ':');) {
        const std::filesystem::path candidate = std::filesystem::path(dir.empty() ? "." : dir) / name;
        if (::access(candidate.c_str(), X_OK) == 0) return candidate.string();
    }
    return {};
}

// --video: the frames encoded by ffmpeg (H.264 in .mp4, or a GIF with its
// own palette), through a temporary file renamed into place.
void encode_video(const std::string& video, const std::vector<std::string>& frames, double fps) {
    const std::string ffmpeg = find_program("ffmpeg");
    if (ffmpeg.empty())
        throw Error("--video: ffmpeg not found on PATH (Debian: apt-get install ffmpeg); the frames are written, "
                    "the video is not");
    const std::filesystem::path target(video);
    const std::string extension = target.extension().string();
    if (extension != ".mp4" && extension != ".gif")
        throw Error("--video: '" + video + "' must end in .mp4 or .gif");
    const std::filesystem::path partial = target.parent_path() / (target.stem().string() + ".partial" + extension);
    // ffmpeg reads a numbered sequence without gaps: the frames (of any
    // step) are linked as 000000.png, 000001.png, ... in a folder of their own.
    const std::filesystem::path links = target.parent_path() / (target.stem().string() + ".frames");
    std::filesystem::remove_all(links);
    std::filesystem::create_directories(links);
    const std::string image_extension = frames.empty() ? ".png" : std::filesystem::path(frames[0]).extension().string();
    for (size_t i = 0; i < frames.size(); ++i) {
        char name[32];
        std::snprintf(name, sizeof name, "%06zu", i);
        std::filesystem::create_symlink(std::filesystem::absolute(frames[i]), links / (name + image_extension));
    }
    std::vector<std::string> argv = {ffmpeg, "-loglevel", "error", "-y", "-framerate", std::to_string(fps),
                                     "-i", (links / ("%06d" + image_extension)).string()};
    if (extension == ".gif")
        argv.insert(argv.end(), {"-vf", "split[a][b];[a]palettegen[p];[b][p]paletteuse"});
    else  // yuv420p (what players take) wants even sides
        argv.insert(argv.end(), {"-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p"});
    argv.push_back(partial.string());
    std::string command;
    for (const std::string& a : argv) command += (command.empty() ? "'" : " '") + a + "'";
    const int status = std::system(command.c_str());
    std::filesystem::remove_all(links);
    if (status != 0) {
        std::filesystem::remove(partial);
        throw Error("--video: ffmpeg failed (exit status " + std::to_string(WEXITSTATUS(status)) + ") making " + video);
    }
    std::filesystem::rename(partial, target);
}

// The folders the outputs go to, made as Blender makes a shot's; called
// once the options are checked, so that a refused command leaves nothing.
void make_output_folders(const RenderArgs& args) {
    for (const auto& out : {args.output, args.aovs, args.svg, args.video}) {
        const std::filesystem::path folder = std::filesystem::path(out).parent_path();
        std::error_code failed;
        if (!out.empty() && !folder.empty()) std::filesystem::create_directories(folder, failed);
        if (failed) throw Error(located(out, "", "cannot make its folder " + folder.string() + ": " + failed.message()));
    }
}

// A shot: every frame of the range posed, rendered and written; a frame's
// files are written while the next one renders.
int run_shot(const RenderArgs& args, const Scene& scene, const Style& style, const RenderOptions& options,
             const WriteOptions& write_options, Registry& registry) {
    const FrameRange range = parse_frame_range(args.frames, args.frames_flag);
    const std::vector<int> numbers = range.frames();
    if (numbers.size() > 1)
        for (const auto& [flag, pattern] : {std::pair{"-o", args.output}, {"--aovs", args.aovs}, {"--svg", args.svg}})
            if (!pattern.empty() && !has_frame_number(pattern))
                throw Error(std::string(flag) + ": '" + pattern + "' has no # for the frame number (a shot of " +
                            std::to_string(numbers.size()) + " frames writes one file a frame, e.g. out_####.png)");
    if (!(args.fps > 0.0) || !std::isfinite(args.fps)) throw Error("--fps: must be a positive number of frames a second");
    const std::vector<const Animation*> animations = shot_animations(scene, args.animation);
    if (animations.empty() && !args.animation.empty())
        throw Error(located(scene.source, "animation", "no animation '" + args.animation + "'"));

    const bool progress = ::isatty(2) && !args.quiet;
    RenderOptions shot_options = options;
    // A shot's AOVs have its motion too (a still's have none to give).
    if (options.aovs) shot_options.extra_groups.insert("motion");
    Shot shot(scene, animations, args.fps, shot_options);
    make_output_folders(args);
    std::future<void> writing;
    std::vector<double> render_ms, write_ms;
    std::vector<std::string> images;
    const auto start = Clock::now();
    for (size_t i = 0; i < numbers.size(); ++i) {
        const int number = numbers[i];
        auto t0 = Clock::now();
        Frame frame = shot.render(number, style, registry);
        render_ms.push_back(ms_since(t0));
        if (writing.valid()) writing.get();  // the previous frame's files, and its error if any
        const FramePaths paths = paths_of(args, number);
        if (!paths.image.empty()) images.push_back(paths.image);
        print_stats(args, frame, number);
        writing = std::async(std::launch::async, [&, paths, frame = std::move(frame)] {
            const auto w0 = Clock::now();
            write_frame(frame, paths, write_options, args);
            write_ms.push_back(ms_since(w0));
        });
        if (progress) {
            const double elapsed = ms_since(start) / 1000.0, rate = double(i + 1) / elapsed;
            std::cerr << "\rtoonkit: frame " << number << "  " << i + 1 << "/" << numbers.size() << "  "
                      << std::fixed << std::setprecision(1) << rate << " frames/s  "
                      << clock_text(double(numbers.size() - i - 1) / rate) << " left   " << std::flush;
        }
    }
    if (writing.valid()) writing.get();
    const double seconds = ms_since(start) / 1000.0;
    if (progress) std::cerr << "\n";
    std::cerr << "toonkit: " << numbers.size() << (numbers.size() == 1 ? " frame (" : " frames (") << args.frames << ") in " << std::fixed
              << std::setprecision(2) << seconds << " s, " << std::setprecision(1) << double(numbers.size()) / seconds
              << " frames/s; per frame (medians) render " << median(render_ms) << " ms, write " << median(write_ms)
              << " ms, written while the next frame rendered\n";
    if (!args.video.empty()) encode_video(args.video, images, args.fps / double(range.step));
    return 0;
}

// This process becomes the Python interpreter running toonkit.distributed.<function>(args)
// (execvp: TOONKIT_PYTHON, else the build's Python3_EXECUTABLE).
[[noreturn]] void exec_python(const std::string& where, const std::string& function,
                              const std::vector<std::string>& args) {
    const char* env_python = std::getenv("TOONKIT_PYTHON");
    const std::string python = env_python && *env_python ? env_python : TOONKIT_PYTHON_EXECUTABLE;
    // The build tree's package (<build>/bin/toonkit -> <build>/python/toonkit); an installed
    // toonkit's is on the interpreter's own path.
    std::error_code ec;
    const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (!ec) {
        const auto package_parent = exe.parent_path().parent_path() / "python";
        if (std::filesystem::exists(package_parent / "toonkit" / "distributed.py")) {
            const char* old = std::getenv("PYTHONPATH");
            std::string path = package_parent.string();
            if (old && *old) path += ":" + std::string(old);
            ::setenv("PYTHONPATH", path.c_str(), 1);
        }
    }
    std::vector<std::string> argv = {python, "-c",
                                     "import sys; from toonkit.distributed import " + function +
                                         "; sys.exit(" + function + "(sys.argv[1:]))"};
    argv.insert(argv.end(), args.begin(), args.end());
    std::vector<char*> raw;
    for (auto& a : argv) raw.push_back(a.data());
    raw.push_back(nullptr);
    std::cout.flush();
    std::cerr.flush();
    ::execvp(python.c_str(), raw.data());
    throw Error(where + ": cannot run the Python interpreter '" + python + "': " + std::strerror(errno) +
                " (set TOONKIT_PYTHON)");
}

// The arguments of toonkit.distributed's commands (_cluster_arguments) for `a`.
std::vector<std::string> cluster_argv(const ClusterArgs& a, bool quiet) {
    std::vector<std::string> argv;
    auto add = [&](const char* flag, const std::string& value) {
        if (value.empty()) return;
        argv.push_back(flag);
        argv.push_back(value);
    };
    auto number = [](double value) {
        std::ostringstream text;
        text << std::setprecision(17) << value;
        return text.str();
    };
    add("--scheduler", a.scheduler);
    add("--scheduler-timeout", number(a.scheduler_timeout));
    add("--tls-ca-file", a.tls_ca_file);
    add("--tls-cert", a.tls_cert);
    add("--tls-key", a.tls_key);
    add("--max-tries", std::to_string(a.max_tries));
    if (a.frame_timeout > 0) add("--frame-timeout", number(a.frame_timeout));
    add("--write-on", a.write_on);
    if (a.progress) argv.push_back("--progress");
    if (a.no_progress) argv.push_back("--no-progress");
    if (quiet) argv.push_back("--quiet");
    return argv;
}

// `render --scheduler ADDRESS`: the shot is handed to the Python package
// (toonkit.distributed.main), which sends its frames to that Dask scheduler;
// this process becomes the interpreter (execv), so its exit code is the shot's.
[[noreturn]] void run_on_scheduler(const RenderArgs& args) {
    const std::string where = "--scheduler " + args.cluster.scheduler;
    if (args.frames.empty())
        throw Error(where + ": needs --frames (a shot to send to the cluster, e.g. --frames 1-240)");
    if (args.scene.empty())
        throw Error(where + ": needs a scene file the workers can read (the built-in teapot is not one)");
    if (args.output.empty() || !has_frame_number(args.output))
        throw Error(where + ": -o: '" + args.output +
                    "' has no # for the frame number (the workers write one file a frame, e.g. out/f_####.png)");
    const std::pair<bool, const char*> unsupported[] = {
        {!args.aovs.empty(), "--aovs"}, {!args.svg.empty(), "--svg"}, {!args.video.empty(), "--video"},
        {args.stats, "--stats"}, {args.explain, "--explain"}, {args.stats_json, "--stats-json"},
        {!args.plugins.empty(), "--plugin"}, {args.up != "y", "--up"}, {args.scale != 1.0, "--scale"}};
    for (const auto& [given, flag] : unsupported)
        if (given)
            throw Error(where + ": " + flag + " is not supported on a cluster yet (docs/design.md, \"Distributed shots\")");

    std::vector<std::string> argv = {args.scene, "--frames", args.frames, "-o", args.output};
    auto add = [&](const char* flag, const std::string& value) {
        argv.push_back(flag);
        argv.push_back(value);
    };
    if (!args.style.empty()) add("--style", args.style);
    if (!args.camera.empty()) add("--camera", args.camera);
    if (!args.animation.empty()) add("--animation", args.animation);
    add("--width", std::to_string(args.width));
    add("--height", std::to_string(args.height));
    add("--ssaa", std::to_string(args.ssaa));
    std::ostringstream fps;
    fps << std::setprecision(17) << args.fps;
    add("--fps", fps.str());
    if (args.threads > 0) add("--threads", std::to_string(args.threads));
    add("--png-bits", std::to_string(args.png_bits));
    add("--png-compression", std::to_string(args.png_compression));
    if (args.chunk > 0) add("--chunk", std::to_string(args.chunk));
    add("--priority", std::to_string(args.priority));
    const std::vector<std::string> cluster = cluster_argv(args.cluster, args.quiet);
    argv.insert(argv.end(), cluster.begin(), cluster.end());
    exec_python(where, "main", argv);
}

}  // namespace

[[noreturn]] void run_shot(const ShotArgs& args) {
    std::vector<std::string> argv = {args.shot_file};
    const std::vector<std::string> cluster = cluster_argv(args.cluster, args.quiet);
    argv.insert(argv.end(), cluster.begin(), cluster.end());
    exec_python("shot " + args.shot_file, "shot_main", argv);
}

int run_render(const RenderArgs& given) {
    RenderArgs args = given;
    if (!args.cluster.scheduler.empty()) run_on_scheduler(args);
    const ClusterArgs& c = args.cluster;
    const std::pair<bool, const char*> cluster_only[] = {
        {args.chunk > 0, "--chunk"}, {args.priority != 0, "--priority"}, {!c.tls_ca_file.empty(), "--tls-ca-file"},
        {!c.tls_cert.empty(), "--tls-cert"}, {!c.tls_key.empty(), "--tls-key"}, {c.frame_timeout > 0, "--frame-timeout"},
        {!c.write_on.empty(), "--write-on"}, {c.max_tries != ClusterArgs{}.max_tries, "--max-tries"},
        {c.progress, "--progress"}, {c.no_progress, "--no-progress"}};
    for (const auto& [given, flag] : cluster_only)
        if (given) throw Error(std::string(flag) + ": needs --scheduler (a shot on a Dask cluster)");
    if (args.output.empty() && args.aovs.empty() && args.svg.empty()) args.output = "toonkit.png";
    if (!args.video.empty() && args.output.empty())
        throw Error("--video: needs -o, the frames to encode (out/f_####.png)");
    if (!args.output.empty()) {
        // Checked before any work: a render is not spent on a file that
        // cannot be written. Outputs are renamed into place, so a device
        // (-o /dev/null) is no target.
        std::error_code ec;
        const auto status = std::filesystem::status(args.output, ec);
        if (std::filesystem::exists(status) && !std::filesystem::is_regular_file(status))
            throw Error("-o " + args.output +
                        ": not a regular file (each output is written beside its target and renamed into place); "
                        "to write only --aovs or --svg, leave -o out");
        if (const std::string problem = image_extension_problem(args.output); !problem.empty())
            throw Error(located(args.output, "", problem));
    }
    Registry& registry = Registry::global();
    for (const auto& p : args.plugins) registry.load_path(p);

    // Refuse before any work: an output must never replace an input.
    std::vector<std::string> inputs;
    if (!args.scene.empty()) inputs.push_back(args.scene);
    if (!args.style.empty()) inputs.push_back(args.style);
    for (const auto& out : {args.output, args.aovs, args.svg, args.video})
        if (!out.empty()) refuse_overwriting_inputs(out, inputs);
    WriteOptions write_options;
    write_options.bits = args.png_bits;
    write_options.png_compression = args.png_compression;
    if (const std::string problem = write_options_problem(write_options, {"--png-bits", "--png-compression"});
        !problem.empty())
        throw Error(problem);
    if (!args.video.empty() && args.frames.empty()) throw Error("--video: needs --frames (a shot to encode)");

    // --threads bounds every stage of the command, the load and the write
    // included, not only render()'s.
    std::optional<tbb::global_control> thread_limit;
    if (args.threads > 0) thread_limit.emplace(tbb::global_control::max_allowed_parallelism, size_t(args.threads));

    auto t0 = Clock::now();
    MeshPlacement placement;
    placement.up = parse_up_axis(args.up, "--up");
    placement.scale = float(args.scale);
    if (args.scene.empty() && (placement.up != MeshPlacement::Up::Y || args.scale != 1.0))
        throw Error("--up and --scale place a scene file's bare mesh; the built-in teapot is placed already");
    Scene scene = args.scene.empty() ? make_teapot_scene() : load_scene(args.scene, placement);
    const double load_ms = ms_since(t0);
    for (const std::string& warning : scene.warnings) std::cerr << "toonkit: warning: " << warning << "\n";
    Style style = args.style.empty() ? Style::default_style(registry) : Style::load(args.style, registry);

    RenderOptions options;
    options.width = args.width;
    options.height = args.height;
    options.ssaa = args.ssaa;
    options.camera = args.camera;
    options.threads = args.threads;
    options.aovs = !args.aovs.empty();
    if (options.aovs) options.extra_groups = all_aov_groups(false);  // a shot adds motion (run_shot)

    if (!args.frames.empty()) return run_shot(args, scene, style, options, write_options, registry);

    Frame frame = render(scene, style, options, registry);
    frame.stats.stage_ms.insert(frame.stats.stage_ms.begin(), {"load", load_ms});
    make_output_folders(args);
    t0 = Clock::now();
    write_frame(frame, {args.output, args.aovs, args.svg}, write_options, args);
    frame.stats.add_time("write", ms_since(t0));
    print_stats(args, frame, std::nullopt);
    return 0;
}

}  // namespace toonkit::cli
