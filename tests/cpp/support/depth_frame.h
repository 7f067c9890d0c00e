// The G-buffer the object-line tests draw against: Z (the visibility test)
// and the id channels, of a scene through its first camera.
#pragma once

#include "toonkit/raster.h"
#include "toonkit/scene.h"

namespace toonkit::test_support {

inline GBuffer depth_and_ids(const Scene& scene, int width, int height) {
    RasterOptions options;
    options.width = width;
    options.height = height;
    options.groups = {"Z", "id"};
    return rasterize_gbuffer(scene, scene.cameras[0], options);
}

}  // namespace toonkit::test_support
