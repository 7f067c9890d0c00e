// modules.h: the modules libtoonkit loads on first use (toonkit_oiio.so for
// OpenImageIO, toonkit_exr.so for OpenEXR, toonkit_raytrace.so for Embree):
// libraries too heavy to load in every process, kept in <libdir>/toonkit/ beside the plugin folder in the
// build and install trees alike.
#pragma once

#include "toonkit/error.h"

#include <cstdint>
#include <mutex>
#include <string>

namespace toonkit {

// Loads <libdir>/toonkit/<file> and returns its entry point `symbol` (the
// library stays loaded for the life of the process), setting `path` to the
// file's; throws toonkit::Error naming `what` when it cannot. `flags` are
// dlopen's.
void* load_module_entry(const std::string& file, const char* symbol, const std::string& what, int flags,
                        std::string& path);

// A module's function table: `symbol` is `const Functions* symbol()`, and
// the table's first member, `version`, must be `version` (a stale module
// left in an install folder is refused). Loaded once, on first use, by
// whichever thread gets here first (the others wait); a failed load is not
// cached: the next call tries again and throws again.
template <typename Functions>
const Functions& load_module(const std::string& file, const char* symbol, const std::string& what, int flags,
                             uint32_t version) {
    static std::mutex mutex;
    static const Functions* loaded = nullptr;
    std::lock_guard<std::mutex> lock(mutex);
    if (loaded) return *loaded;
    std::string path;
    using Entry = const Functions* (*)();
    auto entry = reinterpret_cast<Entry>(load_module_entry(file, symbol, what, flags, path));
    const Functions* found = entry ? entry() : nullptr;
    if (!found || found->version != version)
        throw Error(path + ": not the " + what + " module of this libtoonkit (version " +
                    std::to_string(found ? found->version : 0) + ", expected " + std::to_string(version) + ")");
    loaded = found;
    return *loaded;
}

}  // namespace toonkit
