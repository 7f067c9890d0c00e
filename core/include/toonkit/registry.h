// toonkit/registry.h: finding, loading and instantiating plugins.
//
// Discovery (OpenImageIO-style, but loud): the built-in plugin folder (next to
// libtoonkit, `<libdir>/toonkit/plugins`), then each folder of
// TOONKIT_PLUGIN_PATH (colon-separated), each file named `toonkit_*.so`; or a
// path given to load_path(). A lookup by name opens only `toonkit_<name>.so`,
// the first along the folders that loads and holds that plugin, so a render
// loads the plugins its style names; a name no file is named after, and
// every listing, scans all the files. A file named after its plugin wins over
// one named otherwise, whichever the registry met first. Before calling anything, the ABI is checked: the
// SDK's version, then the compiler's and the standard library's ABI and the
// sizes of the structures that cross the boundary (PluginAbi). Refusals name
// the file: each ABI value found and the one expected, not a toonkit plugin,
// a missing entry point (with dlerror()), two plugins of one name (both
// paths).
#pragma once

#include "toonkit/plugin.h"

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace toonkit {

// A plugin instance as the host sees it: wraps a loaded library's entry
// table (or a Python callable) and turns failures into toonkit::Error naming
// the plugin.
class PluginInstance {
public:
    virtual ~PluginInstance() = default;
    virtual void prepare(const RenderContext& ctx) = 0;
    virtual std::optional<std::string> skip_reason(const RenderContext& ctx) = 0;
    virtual void shade(const RenderContext& ctx, const Rect& tile, ImageRGBA& out) = 0;
    virtual void detect(const RenderContext& ctx, const Rect& tile, Plane& out) = 0;
    virtual void lines(const RenderContext& ctx, std::vector<Polyline>& out) = 0;
    // An image-space detector's EdgeResponse (a mask, unless it says otherwise).
    virtual EdgeResponse response() { return {}; }
};

// One known plugin: its description and how to make instances.
class PluginHandle {
public:
    virtual ~PluginHandle() = default;
    virtual const PluginInfo& info() const = 0;
    virtual const std::string& path() const = 0;  // library path, or "<python>"
    virtual ChannelSet reads(const Params& params) const = 0;
    virtual std::unique_ptr<PluginInstance> create(const Params& params) const = 0;
};

class Registry {
public:
    // The process-wide registry, scanned on first use.
    static Registry& global();

    // Discovery::LoadedOnly: a registry that never scans folders, holding
    // only what is loaded by path or added (for tests and embedding).
    enum class Discovery { ScanFolders, LoadedOnly };
    explicit Registry(Discovery discovery = Discovery::ScanFolders) : m_discovery(discovery) {}
    Registry(const Registry&) = delete;
    Registry& operator=(const Registry&) = delete;

    // Scans the built-in folder and TOONKIT_PLUGIN_PATH (once; rescan() again).
    // find() and get() of a name a file is named after do without it;
    // list(), scan_errors(), add() and load_path() (a new name is checked
    // against every plugin) scan.
    void scan();
    void rescan();
    // Loads one library; throws toonkit::Error with the refusal.
    const PluginHandle& load_path(const std::string& path);
    // Adds a plugin made in-process (Python); its name must be new, or, with
    // Replace::Added, the name of another plugin added this way, which it
    // then replaces (a notebook cell run again re-registers its plugin). A
    // library's name is never taken over. `replaced`, when given, tells
    // whether one was. The replaced handle lives as long as the registry:
    // a render that began with it may still hold it.
    enum class Replace { Never, Added };
    const PluginHandle& add(std::shared_ptr<PluginHandle> handle, Replace replace = Replace::Never,
                            bool* replaced = nullptr);
    // By name; nullptr when unknown. Opens toonkit_<name>.so alone when a
    // folder holds it, else scans.
    const PluginHandle* find(const std::string& name);
    // Throws toonkit::Error "unknown plugin 'x' (did you mean 'y'?); known: ...",
    // and "; <path> holds plugin 'y', not 'x' ..." when toonkit_x.so holds another.
    // With `kind`, the suggestion and the list are of the plugins of that
    // kind (a style's edges[i].plugin lists edge plugins, not shaders); a
    // known plugin of another kind is still returned, for the caller to say so.
    const PluginHandle& get(const std::string& name, const std::string& place = "",
                            std::optional<PluginKind> kind = std::nullopt);
    std::vector<const PluginHandle*> list();
    // Problems met while scanning (refused files); they do not stop a scan.
    std::vector<std::string> scan_errors();

    // The folder holding the built-in plugins.
    static std::string builtin_folder();

private:
    void scan_locked();
    bool known_path_locked(const std::string& path) const;
    // Opens toonkit_<name>.so, the first of the folders that holds it and
    // loads; nullptr when none does (or the file holds another plugin).
    const PluginHandle* open_named_locked(const std::string& name);
    const PluginHandle& insert_locked(std::shared_ptr<PluginHandle> handle);

    std::recursive_mutex m_mutex;
    Discovery m_discovery = Discovery::ScanFolders;
    bool m_scanned = false;
    std::map<std::string, std::shared_ptr<PluginHandle>> m_plugins;
    std::set<std::string> m_added;  // names of the plugins add() made
    std::vector<std::shared_ptr<PluginHandle>> m_replaced;
    std::vector<std::string> m_scan_errors;
    std::set<std::string> m_found_by_file_name;      // plugins loaded from toonkit_<their name>.so
    std::map<std::string, std::string> m_misnamed;  // name a file says -> "<path> holds plugin 'y', not 'x'"
};

// Names within edit distance 2 of `word`, closest first: for "did you mean".
std::vector<std::string> close_matches(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace toonkit
