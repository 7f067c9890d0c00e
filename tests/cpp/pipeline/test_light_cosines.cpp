// test_light_cosines.cpp: the NdotL channel group (toonkit/shading.h,
// light_cosine_plane): the largest clamped N.L over the scene's lights,
// worked out by render() after the rasterizer, against hand-computed values.
#include "toonkit/pipeline.h"
#include "toonkit/raster.h"
#include "toonkit/registry.h"
#include "toonkit/style.h"

#include <gtest/gtest.h>

#include <glm/gtc/matrix_transform.hpp>

#include <cmath>

using namespace toonkit;

namespace {

constexpr int kSize = 64;

// A 1 x 1 square in the z = 0 plane facing +z, seen by an orthographic
// camera on +z with ymag 1: pixel (x, y) is at world (x + 0.5 - 32, 32 - y - 0.5) / 32,
// and the square covers pixels 16 to 47 each way.
Scene square_with(std::vector<Light> lights) {
    Scene scene;
    scene.source = "<square>";
    Mesh mesh;
    mesh.positions = {{-0.5f, -0.5f, 0.0f}, {0.5f, -0.5f, 0.0f}, {0.5f, 0.5f, 0.0f}, {-0.5f, 0.5f, 0.0f}};
    mesh.indices = {0, 1, 2, 0, 2, 3};
    finalize_mesh(mesh);
    scene.meshes.push_back(mesh);
    scene.materials.push_back(Material{});
    scene.instances.push_back(Instance{});
    Camera camera;
    camera.type = Camera::Type::Orthographic;
    camera.ymag = 1.0f;
    camera.camera_to_world = glm::translate(Mat4(1.0f), Vec3(0.0f, 0.0f, 5.0f));
    scene.cameras.push_back(camera);
    scene.lights = std::move(lights);
    return scene;
}

Light sun(Vec3 travel) {
    Light l;
    l.direction = glm::normalize(travel);
    return l;
}

Plane n_dot_l(const Scene& scene, int ssaa = 1) {
    Registry& registry = Registry::global();
    RenderOptions options;
    options.width = options.height = kSize;
    options.ssaa = ssaa;
    options.extra_groups = {"NdotL"};
    return render(scene, Style::default_style(registry), options, registry).aovs.plane("NdotL");
}

}  // namespace

TEST(LightCosines, test01_the_largest_over_directional_lights) {
    // Travelling 60 and 30 degrees from -z: N.L = cos 60 = 0.5 and cos 30.
    const double a = glm::radians(60.0), b = glm::radians(30.0);
    const Plane one = n_dot_l(square_with({sun(Vec3(0.0f, -std::sin(a), -std::cos(a)))}));
    EXPECT_NEAR(one.at(32, 32), 0.5f, 1e-6f);
    const Plane two = n_dot_l(square_with({sun(Vec3(0.0f, -std::sin(a), -std::cos(a))),
                                           sun(Vec3(std::sin(b), 0.0f, -std::cos(b)))}));
    EXPECT_NEAR(two.at(20, 40), float(std::cos(b)), 1e-6f);
    EXPECT_EQ(two.at(0, 0), 0.0f);  // outside the square: background
}

TEST(LightCosines, test02_a_light_behind_the_surface_gives_0_and_a_point_light_its_own_direction) {
    EXPECT_EQ(n_dot_l(square_with({sun(Vec3(0.0f, 0.0f, 1.0f))})).at(32, 32), 0.0f);  // clamped, not -1
    Light point;
    point.type = Light::Type::Point;
    point.position = Vec3(0.0f, 0.0f, 2.0f);
    const Plane p = n_dot_l(square_with({point}));
    // Pixel (44, 20) is at world (12.5 / 32, 11.5 / 32, 0): N.L = 2 / |(0, 0, 2) - that|.
    const double x = 12.5 / 32, y = 11.5 / 32;
    EXPECT_NEAR(p.at(44, 20), float(2.0 / std::sqrt(x * x + y * y + 4.0)), 1e-5f);
}

TEST(LightCosines, test03_supersampled_it_is_the_mean_over_the_pixel) {
    const double a = glm::radians(60.0);
    const Plane p = n_dot_l(square_with({sun(Vec3(0.0f, -std::sin(a), -std::cos(a)))}), 2);
    EXPECT_NEAR(p.at(32, 32), 0.5f, 1e-6f);
    EXPECT_EQ(p.at(5, 32), 0.0f);  // outside the square
}

TEST(LightCosines, test04_the_rasterizer_leaves_it_out) {
    const Scene scene = square_with({sun(Vec3(0.0f, 0.0f, -1.0f))});
    RasterOptions options;
    options.width = options.height = kSize;
    options.groups = {"NdotL"};
    const GBuffer g = rasterize_gbuffer(scene, scene.cameras[0], options);
    EXPECT_FALSE(g.has("NdotL"));
}
