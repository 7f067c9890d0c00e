// The right ABI version but no entry table.
#include "toonkit/plugin.h"

extern "C" __attribute__((visibility("default"))) uint32_t toonkit_plugin_abi_version() {
    return toonkit::kPluginAbiVersion;
}
