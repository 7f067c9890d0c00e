// raytrace_module.h: the boundary between libtoonkit and toonkit_raytrace.so,
// the module that holds every call into Embree (core/raytrace/raytrace_module.cpp;
// toonkit/raytrace.h says why it is a module).
//
// Both sides are built together by this project (same compiler, same
// libstdc++), so the table passes C++ types and the module may throw
// toonkit::Error; kVersion guards a stale module left in an install folder.
#pragma once

#include "toonkit/raytrace.h"

#include <cstdint>

namespace toonkit::raytrace_module {

inline constexpr uint32_t kVersion = 1;

struct Functions {
    uint32_t version;
    RayScene* (*build)(const Scene& scene);  // the caller owns the result
};

}  // namespace toonkit::raytrace_module

// The module's one exported symbol.
extern "C" const toonkit::raytrace_module::Functions* toonkit_raytrace_module();
