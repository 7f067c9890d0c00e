// Plugin discovery and loading (dlopen), and the host side of the boundary.
#include "toonkit/registry.h"

#include "toonkit/error.h"

#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <sstream>

namespace fs = std::filesystem;

namespace toonkit {

const char* to_string(PluginKind kind) { return kind == PluginKind::Shader ? "shader" : "edge"; }

namespace {

// A plugin instance living in a loaded library; every call goes through the
// entry table, whose functions never throw, and failures become an Error
// naming the plugin.
class LibraryInstance final : public PluginInstance {
public:
    LibraryInstance(const PluginEntry* entry, void* object, std::string name)
        : m_entry(entry), m_object(object), m_name(std::move(name)) {}
    ~LibraryInstance() override { m_entry->destroy(m_object); }

    void prepare(const RenderContext& ctx) override {
        std::string error;
        if (!m_entry->prepare(m_object, ctx, error)) fail("prepare", error);
    }
    std::optional<std::string> skip_reason(const RenderContext& ctx) override {
        std::string reason, error;
        if (!m_entry->skip_reason(m_object, ctx, reason, error)) fail("skip_reason", error);
        if (reason.empty()) return std::nullopt;
        return reason;
    }
    void shade(const RenderContext& ctx, const Rect& tile, ImageRGBA& out) override {
        std::string error;
        if (!m_entry->shade(m_object, ctx, tile, out, error)) fail("shade", error);
    }
    void detect(const RenderContext& ctx, const Rect& tile, Plane& out) override {
        std::string error;
        if (!m_entry->detect(m_object, ctx, tile, out, error)) fail("detect", error);
    }
    void lines(const RenderContext& ctx, std::vector<Polyline>& out) override {
        std::string error;
        if (!m_entry->lines(m_object, ctx, out, error)) fail("lines", error);
    }
    EdgeResponse response() override {
        std::string error;
        EdgeResponse out;
        if (!m_entry->response(m_object, out, error)) fail("response", error);
        return out;
    }

private:
    [[noreturn]] void fail(const char* what, const std::string& error) const {
        throw Error("plugin '" + m_name + "': " + what + " failed: " + error);
    }
    const PluginEntry* m_entry;
    void* m_object;
    std::string m_name;
};

class LibraryHandle final : public PluginHandle {
public:
    LibraryHandle(std::string path, const PluginEntry* entry, PluginInfo info)
        : m_path(std::move(path)), m_entry(entry), m_info(std::move(info)) {}

    const PluginInfo& info() const override { return m_info; }
    const std::string& path() const override { return m_path; }
    ChannelSet reads(const Params& params) const override {
        ChannelSet out;
        std::string error;
        if (!m_entry->reads(params, out, error))
            throw Error("plugin '" + m_info.name + "': reads failed: " + error);
        for (const auto& group : out)
            if (!is_channel_group(group))
                throw Error("plugin '" + m_info.name + "' (" + m_path + ") reads unknown channel group '" +
                            group + "'");
        return out;
    }
    std::unique_ptr<PluginInstance> create(const Params& params) const override {
        std::string error;
        void* object = m_entry->create(params, error);
        if (!object) {
            // A ParamError's text, "<parameter>: <message>", is all that
            // crosses the boundary: it is known again by the parameter's name.
            const ParamSpec* named = nullptr;
            for (const ParamSpec& spec : m_info.params)
                if (error.rfind(spec.name + ": ", 0) == 0 && (!named || spec.name.size() > named->name.size()))
                    named = &spec;
            if (named) throw ParamError(named->name, error.substr(named->name.size() + 2));
            throw Error("plugin '" + m_info.name + "': create failed: " + error);
        }
        return std::make_unique<LibraryInstance>(m_entry, object, m_info.name);
    }

private:
    std::string m_path;
    const PluginEntry* m_entry;
    PluginInfo m_info;
};

// "found X, expected Y" for each value of the plugin's ABI that differs
// from the host's, joined by "; "; empty when they all agree.
std::string abi_mismatches(const PluginAbi& found, const PluginAbi& expected) {
    static constexpr std::pair<const char*, uint32_t PluginAbi::*> kFields[] = {
        {"__GXX_ABI_VERSION", &PluginAbi::gxx_abi_version},
        {"_GLIBCXX_USE_CXX11_ABI", &PluginAbi::cxx11_abi},
        {"sizeof(RenderContext)", &PluginAbi::sizeof_render_context},
        {"sizeof(FrameView)", &PluginAbi::sizeof_frame_view},
        {"sizeof(PluginInfo)", &PluginAbi::sizeof_plugin_info},
        {"sizeof(PluginEntry)", &PluginAbi::sizeof_plugin_entry},
        {"sizeof(ParamSpec)", &PluginAbi::sizeof_param_spec},
        {"sizeof(Params)", &PluginAbi::sizeof_params},
        {"sizeof(Plane)", &PluginAbi::sizeof_plane},
        {"sizeof(ImageRGBA)", &PluginAbi::sizeof_image_rgba},
        {"sizeof(Polyline)", &PluginAbi::sizeof_polyline},
        {"sizeof(PassReport)", &PluginAbi::sizeof_pass_report},
        {"sizeof(std::string)", &PluginAbi::sizeof_string},
    };
    std::string out;
    for (const auto& [name, field] : kFields)
        if (found.*field != expected.*field)
            out += std::string(out.empty() ? "" : "; ") + name + " " + std::to_string(found.*field) + ", expected " +
                   std::to_string(expected.*field);
    return out;
}

bool looks_like_plugin_file(const fs::path& p) {
    const std::string name = p.filename().string();
    return name.rfind("toonkit_", 0) == 0 && p.extension() == ".so";
}

// The file toonkit_add_plugin makes for plugin `name`; empty for a name no
// file can be named after (a path, a NUL), which only a full scan can find.
std::string plugin_file_name(const std::string& name) {
    if (name.empty() || name.find('/') != std::string::npos || name.find('\0') != std::string::npos) return "";
    return "toonkit_" + name + ".so";
}

// The plugin name a plugin file's name says: "foo" for toonkit_foo.so.
std::string name_said_by(const fs::path& file) {
    const std::string stem = file.stem().string();
    return stem.substr(std::string("toonkit_").size());
}

// The built-in folder, then each folder of TOONKIT_PLUGIN_PATH: the order in
// which "first one wins".
std::vector<std::string> plugin_folders(const std::string& builtin) {
    std::vector<std::string> folders{builtin};
    if (const char* env = std::getenv("TOONKIT_PLUGIN_PATH")) {
        std::stringstream ss(env);
        std::string item;
        while (std::getline(ss, item, ':'))
            if (!item.empty()) folders.push_back(item);
    }
    return folders;
}

std::shared_ptr<PluginHandle> open_library(const std::string& path) {
    if (!fs::exists(path)) throw Error(path + ": no such plugin file");
    // RTLD_LOCAL keeps each plugin's symbols to itself, so two plugins'
    // entry points never collide.
    void* lib = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!lib) throw Error(path + ": not a loadable library: " + dlerror());
    dlerror();
    using AbiFn = uint32_t (*)();
    auto abi = reinterpret_cast<AbiFn>(dlsym(lib, "toonkit_plugin_abi_version"));
    if (const char* err = dlerror(); err || !abi) {
        std::string message = path + ": not a toonkit plugin (no toonkit_plugin_abi_version symbol: " +
                              std::string(err ? err : "null") + ")";
        dlclose(lib);
        throw Error(message);
    }
    const uint32_t found = abi();
    if (found != kPluginAbiVersion) {
        dlclose(lib);
        throw Error(path + ": plugin ABI version " + std::to_string(found) + ", expected " +
                    std::to_string(kPluginAbiVersion) + " (rebuild the plugin against this toonkit)");
    }
    using AbiTableFn = const PluginAbi* (*)();
    auto abi_table = reinterpret_cast<AbiTableFn>(dlsym(lib, "toonkit_plugin_abi"));
    if (const char* err = dlerror(); err || !abi_table) {
        std::string message = path + ": missing entry point toonkit_plugin_abi: " + std::string(err ? err : "null");
        dlclose(lib);
        throw Error(message);
    }
    if (const std::string mismatches = abi_mismatches(*abi_table(), plugin_abi_of_this_build()); !mismatches.empty()) {
        dlclose(lib);
        throw Error(path + ": built with another toolchain or SDK: " + mismatches +
                    " (rebuild the plugin with the compiler and flags toonkit was built with)");
    }
    using EntryFn = const PluginEntry* (*)();
    auto entry_fn = reinterpret_cast<EntryFn>(dlsym(lib, "toonkit_plugin_entry"));
    if (const char* err = dlerror(); err || !entry_fn) {
        std::string message = path + ": missing entry point toonkit_plugin_entry: " + std::string(err ? err : "null");
        dlclose(lib);
        throw Error(message);
    }
    const PluginEntry* entry = entry_fn();
    if (!entry || entry->abi_version != kPluginAbiVersion) {
        dlclose(lib);
        throw Error(path + ": plugin entry table has ABI version " +
                    std::to_string(entry ? entry->abi_version : 0) + ", expected " +
                    std::to_string(kPluginAbiVersion));
    }
    PluginInfo info;
    std::string error;
    if (!entry->info(info, error)) throw Error(path + ": plugin failed to describe itself: " + error);
    if (info.name.empty()) throw Error(path + ": plugin has an empty name");
    // The library stays loaded for the life of the process: instances and
    // PluginInfo strings may outlive any handle.
    return std::make_shared<LibraryHandle>(path, entry, std::move(info));
}

size_t edit_distance(const std::string& a, const std::string& b) {
    std::vector<size_t> prev(b.size() + 1), cur(b.size() + 1);
    for (size_t j = 0; j <= b.size(); ++j) prev[j] = j;
    for (size_t i = 1; i <= a.size(); ++i) {
        cur[0] = i;
        for (size_t j = 1; j <= b.size(); ++j)
            cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
        std::swap(prev, cur);
    }
    return prev[b.size()];
}

}  // namespace

std::vector<std::string> close_matches(const std::string& word, const std::vector<std::string>& candidates) {
    std::vector<std::pair<size_t, std::string>> scored;
    for (const auto& c : candidates) {
        size_t d = edit_distance(word, c);
        if (d <= 2 && d < std::max(word.size(), c.size())) scored.push_back({d, c});
    }
    std::stable_sort(scored.begin(), scored.end(), [](auto& x, auto& y) { return x.first < y.first; });
    std::vector<std::string> out;
    for (auto& s : scored) out.push_back(s.second);
    return out;
}

Registry& Registry::global() {
    static Registry registry;
    return registry;
}

std::string Registry::builtin_folder() {
    // The build tree mirrors the install tree: <libdir>/libtoonkit.so and
    // <libdir>/toonkit/plugins/.
    Dl_info info{};
    if (dladdr(reinterpret_cast<void*>(&Registry::builtin_folder), &info) && info.dli_fname)
        return (fs::path(info.dli_fname).parent_path() / "toonkit" / "plugins").string();
    return "";
}

void Registry::scan() {
    std::lock_guard<std::recursive_mutex> lock(m_mutex);
    if (!m_scanned) scan_locked();
}

void Registry::rescan() {
    std::lock_guard<std::recursive_mutex> lock(m_mutex);
    scan_locked();
}

void Registry::scan_locked() {
    m_scanned = true;
    m_scan_errors.clear();
    m_misnamed.clear();
    if (m_discovery == Discovery::LoadedOnly) return;
    for (const auto& folder : plugin_folders(builtin_folder())) {
        std::error_code ec;
        if (folder.empty() || !fs::is_directory(folder, ec)) continue;
        std::vector<fs::path> files;
        for (const auto& e : fs::directory_iterator(folder, ec))
            if (e.is_regular_file() && looks_like_plugin_file(e.path())) files.push_back(e.path());
        std::sort(files.begin(), files.end());  // a stable order, so "first one wins" is predictable
        for (const auto& f : files) {
            const std::string path = fs::weakly_canonical(f).string();
            if (known_path_locked(path)) continue;
            try {
                std::shared_ptr<PluginHandle> handle = open_library(path);
                const std::string name = handle->info().name;
                const bool named_after = name_said_by(f) == name;
                if (!named_after)
                    m_misnamed[name_said_by(f)] = path + " holds plugin '" + name + "', not '" + name_said_by(f) + "'";
                auto it = m_plugins.find(name);
                if (named_after && it != m_plugins.end() && !m_found_by_file_name.count(name) && !m_added.count(name)) {
                    // A lookup by name opens only the file named after the
                    // plugin, so that file wins over one named otherwise
                    // whichever way the registry met them first.
                    m_scan_errors.push_back("two plugins named '" + name + "': " + path + " and " + it->second->path());
                    m_replaced.push_back(std::move(it->second));
                    it->second = std::move(handle);
                    m_found_by_file_name.insert(name);
                    continue;
                }
                insert_locked(std::move(handle));
                if (named_after) m_found_by_file_name.insert(name);
            } catch (const Error& e) {
                m_scan_errors.push_back(e.what());
            }
        }
    }
}

bool Registry::known_path_locked(const std::string& path) const {
    for (const auto& [name, handle] : m_plugins)
        if (handle->path() == path) return true;
    return false;
}

const PluginHandle* Registry::open_named_locked(const std::string& name) {
    const std::string file_name = plugin_file_name(name);
    if (m_discovery == Discovery::LoadedOnly || file_name.empty()) return nullptr;
    for (const auto& folder : plugin_folders(builtin_folder())) {
        std::error_code ec;
        const fs::path file = fs::path(folder) / file_name;
        if (folder.empty() || !fs::is_regular_file(file, ec)) continue;
        const std::string path = fs::weakly_canonical(file).string();
        if (known_path_locked(path)) continue;  // loaded under another name: what the scan says of it stands
        std::shared_ptr<PluginHandle> handle;
        try {
            handle = open_library(path);
        } catch (const Error&) {
            continue;  // refused: the full scan records why, and a later folder's file may still serve
        }
        if (handle->info().name != name) {
            // Not inserted here: under its own name it is one of the scan's
            // plugins, and only the scan knows which of a name comes first.
            m_misnamed[name] = path + " holds plugin '" + handle->info().name + "', not '" + name + "'";
            continue;
        }
        m_found_by_file_name.insert(name);
        return &insert_locked(std::move(handle));
    }
    return nullptr;
}

const PluginHandle& Registry::insert_locked(std::shared_ptr<PluginHandle> handle) {
    const std::string& name = handle->info().name;
    auto it = m_plugins.find(name);
    if (it != m_plugins.end())
        throw Error("two plugins named '" + name + "': " + it->second->path() + " and " + handle->path());
    return *(m_plugins[name] = std::move(handle));
}

const PluginHandle& Registry::load_path(const std::string& path) {
    std::lock_guard<std::recursive_mutex> lock(m_mutex);
    scan();
    const std::string canonical = fs::weakly_canonical(path).string();
    for (const auto& [name, handle] : m_plugins)
        if (handle->path() == canonical) return *handle;
    return insert_locked(open_library(canonical));
}

const PluginHandle& Registry::add(std::shared_ptr<PluginHandle> handle, Replace replace, bool* replaced) {
    std::lock_guard<std::recursive_mutex> lock(m_mutex);
    scan();
    const std::string name = handle->info().name;
    auto it = m_plugins.find(name);
    const bool replacing = replace == Replace::Added && it != m_plugins.end() && m_added.count(name) > 0;
    if (replaced) *replaced = replacing;
    if (replacing) {
        m_replaced.push_back(std::move(it->second));
        m_plugins.erase(it);
    }
    const PluginHandle& added = insert_locked(std::move(handle));
    m_added.insert(name);
    return added;
}

const PluginHandle* Registry::find(const std::string& name) {
    std::lock_guard<std::recursive_mutex> lock(m_mutex);
    if (auto it = m_plugins.find(name); it != m_plugins.end()) return it->second.get();
    if (m_scanned) return nullptr;
    // Only the file named after the plugin is opened (a render loads the
    // plugins its style names, not every one installed); the full scan
    // finds what no file is named after.
    if (const PluginHandle* handle = open_named_locked(name)) return handle;
    scan_locked();
    auto it = m_plugins.find(name);
    return it == m_plugins.end() ? nullptr : it->second.get();
}

const PluginHandle& Registry::get(const std::string& name, const std::string& place,
                                  std::optional<PluginKind> kind) {
    if (const PluginHandle* h = find(name)) return *h;
    std::vector<std::string> names;
    size_t refused = 0;
    std::string misnamed;
    {
        std::lock_guard<std::recursive_mutex> lock(m_mutex);
        for (const auto& [n, h] : m_plugins)
            if (!kind || h->info().kind == *kind) names.push_back(n);
        refused = m_scan_errors.size();
        if (auto it = m_misnamed.find(name); it != m_misnamed.end()) misnamed = it->second;
    }
    std::string msg = (place.empty() ? "" : place + ": ") + "unknown plugin '" + name + "'";
    auto close = close_matches(name, names);
    if (!close.empty()) msg += " (did you mean '" + close.front() + "'?)";
    std::string known;
    for (size_t i = 0; i < names.size(); ++i) known += (i ? ", " : "") + names[i];
    if (known.empty()) known = "none";
    msg += std::string("; known") + (!kind ? "" : *kind == PluginKind::Shader ? " shaders" : " edge plugins") + ": " +
           known;
    if (refused)
        msg += " (" + std::to_string(refused) + " plugin file" + (refused > 1 ? "s were" : " was") +
               " refused: `toonkit plugins` says why)";
    else if (names.empty())
        msg += " (no plugin in " + builtin_folder() + " nor on TOONKIT_PLUGIN_PATH)";
    if (!misnamed.empty()) msg += "; " + misnamed + " (a plugin file is named toonkit_<plugin name>.so)";
    throw Error(msg);
}

std::vector<const PluginHandle*> Registry::list() {
    std::lock_guard<std::recursive_mutex> lock(m_mutex);
    scan();
    std::vector<const PluginHandle*> out;
    for (const auto& [n, h] : m_plugins) out.push_back(h.get());
    return out;
}

std::vector<std::string> Registry::scan_errors() {
    std::lock_guard<std::recursive_mutex> lock(m_mutex);
    scan();
    return m_scan_errors;
}

}  // namespace toonkit
