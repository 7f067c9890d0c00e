// modules.cpp: finding and loading libtoonkit's own modules (modules.h).
#include "support/modules.h"

#include "toonkit/error.h"

#include <dlfcn.h>

#include <filesystem>

namespace fs = std::filesystem;

namespace toonkit {

void* load_module_entry(const std::string& file, const char* symbol, const std::string& what, int flags,
                        std::string& path) {
    Dl_info info{};
    if (!dladdr(reinterpret_cast<void*>(&load_module_entry), &info) || !info.dli_fname)
        throw Error("cannot find libtoonkit's folder, where toonkit/" + file + " (" + what + ") is");
    path = (fs::path(info.dli_fname).parent_path() / "toonkit" / file).string();
    void* library = dlopen(path.c_str(), flags | RTLD_LOCAL);
    if (!library) throw Error(path + ": cannot load " + what + "'s module: " + dlerror());
    return dlsym(library, symbol);
}

}  // namespace toonkit
