// libFuzzer target: one scene loader, chosen at build time by
// TOONKIT_FUZZ_EXTENSION (".gltf", ".ply", ".obj"); a glTF input that starts
// with the GLB magic is written as .glb. A loaded scene is also finalized as
// the pipeline would use it (check_renderable), so what a loader lets through
// is checked too.
#include "fuzz_common.h"

#include "toonkit/loaders.h"

#include <cstring>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    std::string extension = TOONKIT_FUZZ_EXTENSION;
    if (extension == ".gltf" && size >= 4 && std::memcmp(data, "glTF", 4) == 0) extension = ".glb";
    const std::string path = fuzz::write_input(data, size, extension);
    fuzz::expect_clean([&] {
        toonkit::Scene s = toonkit::load_scene(path);
        s.check_renderable();
    });
    std::remove(path.c_str());
    return 0;
}
