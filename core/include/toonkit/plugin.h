// toonkit/plugin.h: the plugin SDK, and all a plugin compiles against.
//
// A plugin is one .cpp file built into its own shared library. It defines one
// class deriving from toonkit::Shader (a fill colour per pixel),
// toonkit::EdgeDetector (an image-space edge strength per pixel) or
// toonkit::LineGenerator (object-space polylines), with
//
//   static toonkit::PluginInfo info();                       // name, doc, parameter table
//   static toonkit::ChannelSet reads(const toonkit::Params&); // channel groups it reads
//   static std::unique_ptr<Class> create(const toonkit::Params&);  // reads typed values,
//                                                            // calls a plain constructor
//
// and ends with TOONKIT_EXPORT_PLUGIN(Class). The macro exports three C
// symbols: `toonkit_plugin_abi_version` and `toonkit_plugin_abi`, which the
// host checks before anything else (the SDK's version, the compiler's and
// the standard library's ABI, the sizes of what crosses the boundary), and
// `toonkit_plugin_entry`, a table of functions that catch every exception on
// the plugin's side and hand back a message instead: no exception crosses the
// boundary.
//
// A plugin sees the frame through RenderContext::frame (FrameView): typed
// accessors to the G-buffer's planes and what the host measured of the frame;
// nothing of the rasterizer's internals.
//
// Parameters arrive already validated against info().params, so create() can
// trust types and ranges. Defining TOONKIT_PLUGIN_STATIC before including a
// plugin's .cpp makes the macro expand to nothing, so a unit test can build
// the class directly.
#pragma once

#include "toonkit/gbuffer.h"
#include "toonkit/image.h"
#include "toonkit/lines.h"
#include "toonkit/params.h"
#include "toonkit/scene.h"

#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

namespace toonkit {

// Bumped whenever anything a plugin sees changes layout: the types in this
// header and the ones it includes. 2: PassReport carries signed_fill;
// 4: ParamType::Path; 5: RasterStats carries per-tile depth ranges and the
// passes' times; 6: large pixel buffers come from allocate_large_buffer and
// go back to free_large_buffer (image.h), not malloc and free; 7: plugins see
// a FrameView, not the G-buffer and RasterStats; EdgeDetector and
// LineGenerator are separate bases; ParamType::IntChoice; PluginAbi;
// 8: EdgeDetector::response (EdgeResponse), Polyline::detector, ParamSpec::allow_auto;
// 9: Polyline carries view, angle, instance(_b), material(_b), qi;
// RenderContext::max_qi.
constexpr uint32_t kPluginAbiVersion = 9;

enum class PluginKind { Shader, Edge };
const char* to_string(PluginKind kind);

// What an edge plugin produces; it follows from the base class.
enum class EdgeOutput {
    Image,  // an edge-strength Plane in [0, 1], per pixel (EdgeDetector)
    Lines,  // object-space polylines, drawn by the compositor (LineGenerator)
};

// How the host calls shade() or detect().
enum class Tiling {
    PerTile,     // once per tile, in parallel, skipping tiles without geometry
    WholeFrame,  // once, with the whole frame as the tile (Python plugins)
};

struct PluginInfo {
    std::string name;
    PluginKind kind = PluginKind::Shader;   // set by plugin_info<Class>() from the base class
    EdgeOutput output = EdgeOutput::Image;  // likewise
    std::string doc;  // one line
    std::vector<ParamSpec> params;
    // Image-space plugins: how far (in pixels) detect() reads around a pixel.
    // The host skips a tile when no geometry lies within this margin of it.
    int radius = 1;
    Tiling tiling = Tiling::PerTile;
};

// A report a plugin can add to, for `--stats`, `--explain` and frame.stats.
// Thread-safe.
class PassReport {
public:
    void skip(const std::string& what, const std::string& why) {
        std::lock_guard<std::mutex> lock(m_mutex);
        m_skips.push_back({what, why});
    }
    void count(const std::string& counter, int64_t amount) {
        std::lock_guard<std::mutex> lock(m_mutex);
        for (auto& c : m_counters)
            if (c.first == counter) { c.second += amount; return; }
        m_counters.push_back({counter, amount});
    }
    std::vector<std::pair<std::string, std::string>> skips() const {
        std::lock_guard<std::mutex> lock(m_mutex);
        return m_skips;
    }
    std::vector<std::pair<std::string, int64_t>> counters() const {
        std::lock_guard<std::mutex> lock(m_mutex);
        return m_counters;
    }
    // A shader whose fill holds signed values (a normal map in [-1, 1]) says
    // so in prepare(): the frame is then written as 0.5 + 0.5 v to a display
    // file (Frame::signed_fill), as it is to EXR. It depends on the
    // parameters (one_pass's |N| is not signed), hence not in PluginInfo.
    void set_signed_fill() { m_signed_fill = true; }
    bool signed_fill() const { return m_signed_fill; }

private:
    std::atomic<bool> m_signed_fill{false};
    mutable std::mutex m_mutex;
    std::vector<std::pair<std::string, std::string>> m_skips;
    std::vector<std::pair<std::string, int64_t>> m_counters;
};

// The frame's depth range over its covered pixels (A > 0, Z finite). Empty
// (nearest > farthest) when nothing is covered.
struct DepthRange {
    float nearest = std::numeric_limits<float>::infinity();
    float farthest = -std::numeric_limits<float>::infinity();
    bool empty() const { return !(nearest <= farthest); }
};

// The planes of one channel group, for the typed accessors below.
struct VectorPlanes {
    const Plane& x;
    const Plane& y;
    const Plane& z;
};
struct ColorPlanes {
    const Plane& r;
    const Plane& g;
    const Plane& b;
};
struct UvPlanes {
    const Plane& u;
    const Plane& v;
};

// Which tiles of the frame hold geometry, as the host knows them: tiles of
// `size` pixels square, row-major, `flags` holding one byte per tile.
struct TileGeometry {
    int size = 0;
    int tiles_x = 0, tiles_y = 0;
    const uint8_t* flags = nullptr;
};

// The frame a plugin reads: the G-buffer's planes through typed accessors
// (each throws a toonkit::Error naming the group when the frame lacks it:
// the plugin's reads() must list it; "Z" and "A" are always there), and what
// the host measured of it. It holds no pixels of its own: the host fills it
// from the G-buffer and the rasterizer's statistics, which outlive it.
class FrameView {
public:
    FrameView(const GBuffer& gbuffer, std::optional<DepthRange> depth_range, TileGeometry tiles)
        : m_gbuffer(&gbuffer), m_depth_range(depth_range), m_tiles(tiles) {}

    int width() const { return m_gbuffer->width(); }
    int height() const { return m_gbuffer->height(); }

    const Plane& depth() const;         // Z: view depth, +inf on the background
    const Plane& coverage() const;      // A
    VectorPlanes normal() const;        // N: world-space normal
    VectorPlanes view_normal() const;   // Nv: camera-space normal
    ColorPlanes albedo() const;         // albedo
    UvPlanes uv() const;                // uv
    const Plane& object_id() const;     // id.object
    const Plane& material_id() const;   // id.material
    // Any channel by name ("N.X"), for a plugin that picks its source by
    // parameter; throws like the accessors above.
    const Plane& plane(const std::string& channel) const;
    bool has(const std::string& channel) const { return m_gbuffer->has(channel); }
    // The whole G-buffer, for the core's kernels that take one (edge windows,
    // object-space lines, filters).
    const GBuffer& gbuffer() const { return *m_gbuffer; }

    // Throws toonkit::Error when the host measured none (a frame made by
    // hand without the rasterizer's per-tile depths).
    DepthRange depth_range() const;
    const TileGeometry& tiles() const { return m_tiles; }
    bool tile_has_geometry(int tile_x, int tile_y) const {
        return m_tiles.flags[size_t(tile_y) * size_t(m_tiles.tiles_x) + size_t(tile_x)] != 0;
    }

private:
    const GBuffer* m_gbuffer;
    std::optional<DepthRange> m_depth_range;
    TileGeometry m_tiles;
};

// Everything a plugin sees of the frame being rendered. All buffers are at the
// working resolution (output size times ssaa).
struct RenderContext {
    const Scene& scene;
    const Camera& camera;
    FrameView frame;
    int width = 0, height = 0;  // of the G-buffer
    int ssaa = 1;
    PassReport* report = nullptr;  // never null during a render
    // Line generators also return the hidden parts of their lines whose
    // quantitative invisibility is at most this (Polyline::qi); 0: visible
    // parts only. The host sets it from the style's line sets, so hidden
    // lines cost nothing unless a line set draws them.
    int max_qi = 0;
};

class Shader {
public:
    virtual ~Shader() = default;
    // Once per frame, before any shade() call: per-frame set-up and skip
    // decisions (report them through ctx.report).
    virtual void prepare(const RenderContext& /*ctx*/) {}
    // Linear RGB fill of the covered pixels (A > 0) of `tile` into `out`
    // (alpha is set by the compositor). `out` is 0 over the tile on entry.
    // Called concurrently for distinct tiles.
    virtual void shade(const RenderContext& ctx, const Rect& tile, ImageRGBA& out) const = 0;
};

// What an image-space detector's plane holds and how the host finishes it
// (docs/design.md, "Centre lines").
enum class RawMask {
    Step,    // s >= T: 1, else 0 (sobel)
    Square,  // min((s / T)^2, 1): the paper's contour p
};
struct EdgeResponse {
    // false: detect() wrote a mask in [0, 1], drawn as it is (every detector
    // that says nothing else, and a detector's raw look at a set threshold).
    // true: detect() wrote a strength s >= 0 in the detector's own units, 0
    // on the background, and the host finishes it as below.
    bool strength = false;
    float threshold = 0.0f;    // T > 0; 0: set from the frame (docs/design.md, "Automatic thresholds")
    bool thin = true;          // centre lines, drawn as polylines of the line width
    float low = 0.8f;          // hysteresis: a line goes on down to s >= low * T, in (0, 1]
    RawMask raw = RawMask::Step;  // thin false: the mask the host makes of s
    std::string source;        // what found the lines, "sobel:Nv": the SVG's data-source
};

// The parameters of a detector's centre lines, shared by the built-in ones:
// `thin` (centre lines, or the thresholded strength as the paper draws it)
// and `low` (the hysteresis' low threshold, a fraction of the threshold).
inline ParamSpec param_thin() {
    return param_bool("thin", true,
                      "one centre line per edge at the line width (false: the thresholded strength, the paper's look)");
}
inline ParamSpec param_low() {
    return param_float("low", 0.8, 0.0, 1.0, "hysteresis: a centre line goes on down to low x the threshold",
                       LowerBound::Exclusive);
}

// The response of a detector with the parameters above and a threshold
// parameter that may be "auto": a strength to finish when it is thin or its
// threshold is automatic, else a mask (the plugin thresholds it itself, as
// the paper draws it). `source` tags the lines ("sobel:Nv").
inline EdgeResponse strength_response(const Params& p, const std::string& threshold_param, RawMask raw,
                                      std::string source) {
    EdgeResponse r;
    const bool automatic = p.is_auto(threshold_param);
    if (!p.get_bool("thin") && !automatic) return r;
    r.strength = true;
    r.threshold = automatic ? 0.0f : float(p.get_float(threshold_param));
    r.thin = p.get_bool("thin");
    r.low = p.has("low") ? float(p.get_float("low")) : 1.0f;
    r.raw = raw;
    r.source = std::move(source);
    return r;
}

// An image-space edge plugin: a strength per pixel, composited as a mask or
// traced to centre lines (response()).
class EdgeDetector {
public:
    virtual ~EdgeDetector() = default;
    // What detect() writes; the default is a mask drawn as it is.
    virtual EdgeResponse response() const { return {}; }
    // A reason to skip this detector for the whole frame (for example, its
    // source cannot vary in this scene), or nothing.
    virtual std::optional<std::string> skip_reason(const RenderContext& /*ctx*/) const { return std::nullopt; }
    virtual void prepare(const RenderContext& /*ctx*/) {}
    // Edge strength in [0, 1] for the pixels of `tile`; `out` is 0 over the
    // tile on entry. Called concurrently for distinct tiles.
    virtual void detect(const RenderContext& ctx, const Rect& tile, Plane& out) const = 0;
};

// An object-space edge plugin: polylines, drawn by the compositor.
class LineGenerator {
public:
    virtual ~LineGenerator() = default;
    // As EdgeDetector::skip_reason.
    virtual std::optional<std::string> skip_reason(const RenderContext& /*ctx*/) const { return std::nullopt; }
    virtual void prepare(const RenderContext& /*ctx*/) {}
    // The visible polylines, in working pixel coordinates. Called once per frame.
    virtual void lines(const RenderContext& ctx, std::vector<Polyline>& out) const = 0;
};

// Class::info() with the kind and the output that its base class gives: what
// the host sees of a plugin (TOONKIT_EXPORT_PLUGIN hands this over).
template <typename Class>
PluginInfo plugin_info() {
    constexpr bool is_shader = std::is_base_of_v<Shader, Class>;
    constexpr bool is_detector = std::is_base_of_v<EdgeDetector, Class>;
    constexpr bool is_generator = std::is_base_of_v<LineGenerator, Class>;
    static_assert(int(is_shader) + int(is_detector) + int(is_generator) == 1,
                  "a toonkit plugin derives from exactly one of toonkit::Shader, toonkit::EdgeDetector and "
                  "toonkit::LineGenerator");
    PluginInfo info = Class::info();
    info.kind = is_shader ? PluginKind::Shader : PluginKind::Edge;
    info.output = is_generator ? EdgeOutput::Lines : EdgeOutput::Image;
    return info;
}

// The table behind `toonkit_plugin_entry`. Every function returns false and
// fills `error` instead of throwing.
struct PluginEntry {
    uint32_t abi_version;
    bool (*info)(PluginInfo& out, std::string& error);
    bool (*reads)(const Params& params, ChannelSet& out, std::string& error);
    void* (*create)(const Params& params, std::string& error);
    void (*destroy)(void* instance);
    bool (*prepare)(void* instance, const RenderContext& ctx, std::string& error);
    bool (*skip_reason)(void* instance, const RenderContext& ctx, std::string& reason, std::string& error);
    bool (*shade)(void* instance, const RenderContext& ctx, const Rect& tile, ImageRGBA& out, std::string& error);
    bool (*detect)(void* instance, const RenderContext& ctx, const Rect& tile, Plane& out, std::string& error);
    bool (*lines)(void* instance, const RenderContext& ctx, std::vector<Polyline>& out, std::string& error);
    bool (*response)(void* instance, EdgeResponse& out, std::string& error);
};

// What a plugin was built with, behind `toonkit_plugin_abi`: a plugin built
// by another compiler, with another standard library ABI or against headers
// whose structures differ would crash on its first call, so the host compares
// this with its own before calling anything else. Plain integers only, so
// that the host can read it from any such plugin (once the version matched).
struct PluginAbi {
    uint32_t version;
    uint32_t gxx_abi_version;  // __GXX_ABI_VERSION
    uint32_t cxx11_abi;        // _GLIBCXX_USE_CXX11_ABI
    // sizeof of the structures that cross the boundary.
    uint32_t sizeof_render_context;
    uint32_t sizeof_frame_view;
    uint32_t sizeof_plugin_info;
    uint32_t sizeof_plugin_entry;
    uint32_t sizeof_param_spec;
    uint32_t sizeof_params;
    uint32_t sizeof_plane;
    uint32_t sizeof_image_rgba;
    uint32_t sizeof_polyline;
    uint32_t sizeof_pass_report;
    uint32_t sizeof_string;
};

// The ABI of the code that includes this: the host's in libtoonkit, a
// plugin's in the plugin (inline, so each side computes its own).
inline PluginAbi plugin_abi_of_this_build() {
    PluginAbi abi{};
    abi.version = kPluginAbiVersion;
#if defined(__GXX_ABI_VERSION)
    abi.gxx_abi_version = __GXX_ABI_VERSION;
#endif
#if defined(_GLIBCXX_USE_CXX11_ABI)
    abi.cxx11_abi = _GLIBCXX_USE_CXX11_ABI;
#endif
    abi.sizeof_render_context = sizeof(RenderContext);
    abi.sizeof_frame_view = sizeof(FrameView);
    abi.sizeof_plugin_info = sizeof(PluginInfo);
    abi.sizeof_plugin_entry = sizeof(PluginEntry);
    abi.sizeof_param_spec = sizeof(ParamSpec);
    abi.sizeof_params = sizeof(Params);
    abi.sizeof_plane = sizeof(Plane);
    abi.sizeof_image_rgba = sizeof(ImageRGBA);
    abi.sizeof_polyline = sizeof(Polyline);
    abi.sizeof_pass_report = sizeof(PassReport);
    abi.sizeof_string = sizeof(std::string);
    return abi;
}

namespace detail {

template <typename F>
bool guarded(std::string& error, F&& f) noexcept {
    try {
        f();
        return true;
    } catch (const std::exception& e) {
        error = e.what();
    } catch (...) {
        error = "unknown exception";
    }
    return false;
}

template <typename Class>
PluginEntry make_entry() {
    constexpr bool is_shader = std::is_base_of_v<Shader, Class>;
    constexpr bool is_detector = std::is_base_of_v<EdgeDetector, Class>;
    constexpr bool is_generator = std::is_base_of_v<LineGenerator, Class>;
    PluginEntry e{};
    e.abi_version = kPluginAbiVersion;
    e.info = [](PluginInfo& out, std::string& error) { return guarded(error, [&] { out = plugin_info<Class>(); }); };
    e.reads = [](const Params& p, ChannelSet& out, std::string& error) {
        return guarded(error, [&] { out = Class::reads(p); });
    };
    e.create = [](const Params& p, std::string& error) -> void* {
        void* made = nullptr;
        guarded(error, [&] {
            std::unique_ptr<Class> object = Class::create(p);
            made = object.release();
        });
        return made;
    };
    e.destroy = [](void* instance) { delete static_cast<Class*>(instance); };
    e.prepare = [](void* instance, const RenderContext& ctx, std::string& error) {
        return guarded(error, [&] { static_cast<Class*>(instance)->prepare(ctx); });
    };
    e.skip_reason = [](void* instance, const RenderContext& ctx, std::string& reason, std::string& error) {
        return guarded(error, [&] {
            if constexpr (is_shader) {
                reason.clear();
            } else {
                auto why = static_cast<Class*>(instance)->skip_reason(ctx);
                reason = why ? *why : std::string();
            }
        });
    };
    e.shade = [](void* instance, const RenderContext& ctx, const Rect& tile, ImageRGBA& out, std::string& error) {
        return guarded(error, [&] {
            if constexpr (is_shader) static_cast<Class*>(instance)->shade(ctx, tile, out);
        });
    };
    e.detect = [](void* instance, const RenderContext& ctx, const Rect& tile, Plane& out, std::string& error) {
        return guarded(error, [&] {
            if constexpr (is_detector) static_cast<Class*>(instance)->detect(ctx, tile, out);
        });
    };
    e.lines = [](void* instance, const RenderContext& ctx, std::vector<Polyline>& out, std::string& error) {
        return guarded(error, [&] {
            if constexpr (is_generator) static_cast<Class*>(instance)->lines(ctx, out);
        });
    };
    e.response = [](void* instance, EdgeResponse& out, std::string& error) {
        return guarded(error, [&] {
            if constexpr (is_detector) out = static_cast<Class*>(instance)->response();
            else out = EdgeResponse{};
        });
    };
    return e;
}

}  // namespace detail
}  // namespace toonkit

#if defined(TOONKIT_PLUGIN_STATIC)
#define TOONKIT_EXPORT_PLUGIN(Class)
#else
#define TOONKIT_EXPORT_PLUGIN(Class)                                                          \
    extern "C" __attribute__((visibility("default"))) uint32_t toonkit_plugin_abi_version() { \
        return toonkit::kPluginAbiVersion;                                                    \
    }                                                                                         \
    extern "C" __attribute__((visibility("default"))) const toonkit::PluginAbi*               \
    toonkit_plugin_abi() {                                                                    \
        static const toonkit::PluginAbi abi = toonkit::plugin_abi_of_this_build();            \
        return &abi;                                                                          \
    }                                                                                         \
    extern "C" __attribute__((visibility("default"))) const toonkit::PluginEntry*             \
    toonkit_plugin_entry() {                                                                  \
        static const toonkit::PluginEntry entry = toonkit::detail::make_entry<Class>();      \
        return &entry;                                                                        \
    }
#endif
