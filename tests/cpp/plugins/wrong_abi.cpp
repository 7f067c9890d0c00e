// A library that claims to be a toonkit plugin of another ABI version; the
// registry must refuse it before calling anything else.
#include <cstdint>

extern "C" __attribute__((visibility("default"))) uint32_t toonkit_plugin_abi_version() { return 999; }
