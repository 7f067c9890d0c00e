// toonkit/plugin.h: the plugin SDK.
//
// A plugin is one .cpp file built into its own shared library. It defines one
// class deriving from toonkit::Shader or toonkit::EdgeDetector with
//
//   static toonkit::PluginInfo info();                       // name, doc, parameter table
//   static toonkit::ChannelSet reads(const toonkit::Params&); // channel groups it reads
//   static std::unique_ptr<Class> create(const toonkit::Params&);  // reads typed values,
//                                                            // calls a plain constructor
//
// and ends with TOONKIT_EXPORT_PLUGIN(Class). The macro exports two C symbols:
// `toonkit_plugin_abi_version`, which the host checks before anything else, and
// `toonkit_plugin_entry`, a table of functions that catch every exception on
// the plugin's side and hand back a message instead: no exception crosses the
// boundary.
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
#include "toonkit/raster.h"
#include "toonkit/scene.h"

#include <atomic>
#include <cstdint>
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
// go back to free_large_buffer (image.h), not malloc and free.
constexpr uint32_t kPluginAbiVersion = 6;

enum class PluginKind { Shader, Edge };
const char* to_string(PluginKind kind);

// What an edge plugin produces.
enum class EdgeOutput {
    Image,  // an edge-strength Plane in [0, 1], per pixel
    Lines,  // object-space polylines, drawn by the compositor
};

struct PluginInfo {
    std::string name;
    PluginKind kind = PluginKind::Shader;
    EdgeOutput output = EdgeOutput::Image;
    std::string doc;  // one line
    std::vector<ParamSpec> params;
    // Image-space plugins: how far (in pixels) detect() reads around a pixel.
    // The host skips a tile when no geometry lies within this margin of it.
    int radius = 1;
    // False: shade()/detect() is called once with the whole frame (used by
    // Python plugins); true: once per tile, in parallel.
    bool tiled = true;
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

// Everything a plugin sees of the frame being rendered. All buffers are at the
// working resolution (output size times ssaa).
struct RenderContext {
    const Scene& scene;
    const Camera& camera;
    const GBuffer& gbuffer;
    const RasterStats& raster;  // tile_has_geometry, for skipping
    int width = 0, height = 0;  // of the G-buffer
    int ssaa = 1;
    PassReport* report = nullptr;  // never null during a render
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

class EdgeDetector {
public:
    virtual ~EdgeDetector() = default;
    // A reason to skip this detector for the whole frame (for example, its
    // source cannot vary in this scene), or nothing.
    virtual std::optional<std::string> skip_reason(const RenderContext& /*ctx*/) const { return std::nullopt; }
    virtual void prepare(const RenderContext& /*ctx*/) {}
    // Image-space plugins: edge strength in [0, 1] for the pixels of `tile`;
    // `out` is 0 over the tile on entry. Called concurrently for distinct tiles.
    virtual void detect(const RenderContext& /*ctx*/, const Rect& /*tile*/, Plane& /*out*/) const {}
    // Object-space plugins: visible polylines in working pixel coordinates.
    virtual void lines(const RenderContext& /*ctx*/, std::vector<Polyline>& /*out*/) const {}
};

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
};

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
    static_assert(is_shader || std::is_base_of_v<EdgeDetector, Class>,
                  "a toonkit plugin derives from toonkit::Shader or toonkit::EdgeDetector");
    PluginEntry e{};
    e.abi_version = kPluginAbiVersion;
    e.info = [](PluginInfo& out, std::string& error) {
        return guarded(error, [&] {
            out = Class::info();
            out.kind = is_shader ? PluginKind::Shader : PluginKind::Edge;
        });
    };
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
            if constexpr (!is_shader) static_cast<Class*>(instance)->detect(ctx, tile, out);
        });
    };
    e.lines = [](void* instance, const RenderContext& ctx, std::vector<Polyline>& out, std::string& error) {
        return guarded(error, [&] {
            if constexpr (!is_shader) static_cast<Class*>(instance)->lines(ctx, out);
        });
    };
    return e;
}

}  // namespace detail
}  // namespace toonkit

#if defined(TOONKIT_PLUGIN_STATIC)
#define TOONKIT_EXPORT_PLUGIN(Class)
#else
#define TOONKIT_EXPORT_PLUGIN(Class)                                                      \
    extern "C" __attribute__((visibility("default"))) uint32_t toonkit_plugin_abi_version() { \
        return toonkit::kPluginAbiVersion;                                                \
    }                                                                                     \
    extern "C" __attribute__((visibility("default"))) const toonkit::PluginEntry*         \
    toonkit_plugin_entry() {                                                              \
        static const toonkit::PluginEntry entry = toonkit::detail::make_entry<Class>();  \
        return &entry;                                                                    \
    }
#endif
