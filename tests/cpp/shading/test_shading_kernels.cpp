// The shared shading kernels of toonkit/shading.h, against hand-computed
// values and at their edges.
#include "toonkit/error.h"
#include "toonkit/shading.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using namespace toonkit;

namespace {

const float kNaN = std::numeric_limits<float>::quiet_NaN();
const float kInf = std::numeric_limits<float>::infinity();

Ramp paper_ramp(RampInterpolation interpolation = RampInterpolation::Constant) {
    return Ramp::from_steps({{0.0, 0.3}, {0.35, 0.6}, {0.75, 1.0}}, interpolation);
}

}  // namespace

TEST(RampConstant, test01_shade_of_the_last_step_at_or_below_the_index) {
    const Ramp ramp = paper_ramp();
    EXPECT_FLOAT_EQ(ramp.lookup(0.2f), 0.3f);
    EXPECT_FLOAT_EQ(ramp.lookup(0.5f), 0.6f);
    EXPECT_FLOAT_EQ(ramp.lookup(0.9f), 1.0f);
}

TEST(RampConstant, test02_exactly_on_a_step_takes_that_step) {
    const Ramp ramp = paper_ramp();
    EXPECT_EQ(ramp.lookup(0.35f), 0.6f);
    EXPECT_EQ(ramp.lookup(std::nextafter(0.35f, 0.0f)), 0.3f);
    EXPECT_EQ(ramp.lookup(0.75f), 1.0f);
    EXPECT_EQ(ramp.lookup(std::nextafter(0.75f, 0.0f)), 0.6f);
}

TEST(RampConstant, test03_at_zero_at_one_and_just_past_one) {
    const Ramp ramp = paper_ramp();
    EXPECT_EQ(ramp.lookup(0.0f), 0.3f);
    EXPECT_EQ(ramp.lookup(1.0f), 1.0f);
    EXPECT_EQ(ramp.lookup(std::nextafter(1.0f, 2.0f)), 1.0f);  // N.L a rounding above 1
    EXPECT_EQ(ramp.lookup(1.0f + 1e-5f), 1.0f);
    EXPECT_EQ(ramp.lookup(-0.5f), 0.3f);  // max(N.L, 0)
    EXPECT_EQ(ramp.lookup(kNaN), 0.3f);   // a NaN index reads as 0
    EXPECT_EQ(ramp.lookup(kInf), 1.0f);
    EXPECT_EQ(ramp.lowest(), 0.3f);
}

TEST(RampConstant, test04_below_the_first_step_takes_the_first_shade) {
    // Blender's ColorRamp: positions below the first element get its colour.
    const Ramp ramp = Ramp::from_steps({{0.4, 0.5}, {0.8, 0.9}}, RampInterpolation::Constant);
    EXPECT_EQ(ramp.lookup(0.0f), 0.5f);
    EXPECT_EQ(ramp.lookup(0.39f), 0.5f);
    EXPECT_EQ(ramp.lookup(0.4f), 0.5f);
    EXPECT_EQ(ramp.lookup(0.8f), 0.9f);
    EXPECT_EQ(ramp.lowest(), 0.5f);
}

TEST(RampConstant, test05_one_step_is_one_shade) {
    const Ramp ramp = Ramp::from_steps({{0.5, 0.7}}, RampInterpolation::Constant);
    for (float i : {0.0f, 0.5f, 1.0f, 2.0f}) EXPECT_EQ(ramp.lookup(i), 0.7f);
}

TEST(RampLinear, test01_blends_between_steps) {
    const Ramp ramp = Ramp::from_steps({{0.0, 0.2}, {0.5, 0.6}, {1.0, 1.0}}, RampInterpolation::Linear);
    EXPECT_FLOAT_EQ(ramp.lookup(0.25f), 0.4f);   // 0.2 + (0.6 - 0.2) * 0.5
    EXPECT_FLOAT_EQ(ramp.lookup(0.75f), 0.8f);   // 0.6 + (1.0 - 0.6) * 0.5
    EXPECT_FLOAT_EQ(ramp.lookup(0.1f), 0.28f);   // 0.2 + 0.4 * 0.2
    EXPECT_EQ(ramp.lookup(0.5f), 0.6f);          // on a step: its shade
    EXPECT_EQ(ramp.lookup(1.0f), 1.0f);
    EXPECT_EQ(ramp.lookup(1.0f + 1e-6f), 1.0f);
}

TEST(RampLinear, test02_outside_the_steps_holds_the_end_shades) {
    const Ramp ramp = Ramp::from_steps({{0.2, 0.5}, {0.8, 1.0}}, RampInterpolation::Linear);
    EXPECT_EQ(ramp.lookup(0.0f), 0.5f);
    EXPECT_EQ(ramp.lookup(0.1f), 0.5f);
    EXPECT_FLOAT_EQ(ramp.lookup(0.5f), 0.75f);
    EXPECT_EQ(ramp.lookup(0.9f), 1.0f);
    EXPECT_EQ(ramp.lookup(kNaN), 0.5f);
}

TEST(RampTexture, test01_constant_maps_index_to_texel_floor_iw) {
    // W = 3 (not a power of two): [0, 1/3) -> 0, [1/3, 2/3) -> 1, [2/3, 1] -> 2.
    const Ramp ramp = Ramp::from_texels({0.1f, 0.5f, 0.9f}, RampInterpolation::Constant);
    EXPECT_EQ(ramp.lookup(0.0f), 0.1f);
    EXPECT_EQ(ramp.lookup(0.3f), 0.1f);   // floor(0.9) = 0
    EXPECT_EQ(ramp.lookup(0.34f), 0.5f);  // floor(1.02) = 1
    EXPECT_EQ(ramp.lookup(0.5f), 0.5f);   // floor(1.5) = 1
    EXPECT_EQ(ramp.lookup(0.9f), 0.9f);   // floor(2.7) = 2
    // Index 1 would be texel W: it reads the last one, never past the end.
    EXPECT_EQ(ramp.lookup(1.0f), 0.9f);
    EXPECT_EQ(ramp.lookup(std::nextafter(1.0f, 2.0f)), 0.9f);
    EXPECT_EQ(ramp.lookup(-1.0f), 0.1f);
    EXPECT_EQ(ramp.lookup(kNaN), 0.1f);
}

TEST(RampTexture, test02_one_texel) {
    for (auto interpolation : {RampInterpolation::Constant, RampInterpolation::Linear}) {
        const Ramp ramp = Ramp::from_texels({0.42f}, interpolation);
        for (float i : {0.0f, 0.5f, 1.0f, 1.5f, kNaN}) EXPECT_EQ(ramp.lookup(i), 0.42f);
    }
}

TEST(RampTexture, test03_linear_blends_between_texel_centres) {
    // Texel centres at 1/6, 1/2, 5/6.
    const Ramp ramp = Ramp::from_texels({0.0f, 0.5f, 1.0f}, RampInterpolation::Linear);
    EXPECT_EQ(ramp.lookup(0.0f), 0.0f);                // before the first centre: clamped
    EXPECT_FLOAT_EQ(ramp.lookup(0.25f), 0.125f);      // u = 0.75 - 0.5 = 0.25 -> 0.5 * 0.25
    EXPECT_FLOAT_EQ(ramp.lookup(0.5f), 0.5f);         // on the middle centre
    EXPECT_FLOAT_EQ(ramp.lookup(2.0f / 3.0f), 0.75f);  // u = 1.5
    EXPECT_EQ(ramp.lookup(1.0f), 1.0f);                // past the last centre: clamped
}

TEST(RampTexture, test04_from_image_uses_the_top_rows_luma) {
    // 4 x 2 (a power of two wide; its second row must be ignored).
    ImageRGBA image(4, 2);
    const float top[4][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0.5f, 0.5f, 0.5f}};
    for (int x = 0; x < 4; ++x) {
        for (int c = 0; c < 3; ++c) {
            image.pixel(x, 0)[c] = top[x][c];
            image.pixel(x, 1)[c] = 0.25f;
        }
        image.pixel(x, 0)[3] = image.pixel(x, 1)[3] = 1.0f;
    }
    const Ramp ramp = Ramp::from_image(image, "ramp.png", RampInterpolation::Constant);
    EXPECT_TRUE(ramp.is_texture());
    EXPECT_EQ(ramp.lookup(0.1f), 0.0f);
    EXPECT_FLOAT_EQ(ramp.lookup(0.3f), 0.3f);   // red: 0.3 R
    EXPECT_FLOAT_EQ(ramp.lookup(0.6f), 0.59f);  // green: 0.59 G
    EXPECT_FLOAT_EQ(ramp.lookup(1.0f), 0.5f);   // grey 0.5: 0.3 + 0.59 + 0.11 = 1
}

TEST(RampTexture, test05_bad_images_are_errors_naming_the_file) {
    try {
        Ramp::from_image(ImageRGBA(), "empty.png", RampInterpolation::Constant);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(std::string(e.what()), "empty.png: ramp texture has no pixels");
    }
    ImageRGBA image(2, 1);
    image.pixel(1, 0)[0] = kNaN;
    try {
        Ramp::from_image(image, "nan.exr", RampInterpolation::Constant);
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(std::string(e.what()), "nan.exr: pixel (1, 0): ramp texel is not finite");
    }
    EXPECT_THROW(Ramp::from_steps({}, RampInterpolation::Constant), Error);
    EXPECT_THROW(Ramp::from_texels({}, RampInterpolation::Constant), Error);
}

TEST(RampInterpolationName, test01_parses_and_refuses) {
    EXPECT_EQ(parse_ramp_interpolation("constant"), RampInterpolation::Constant);
    EXPECT_EQ(parse_ramp_interpolation("linear"), RampInterpolation::Linear);
    EXPECT_THROW(parse_ramp_interpolation("cubic", "interpolation"), Error);
}

TEST(ClampedCosine, test01_clamps_and_never_gives_na_n) {
    EXPECT_FLOAT_EQ(clamped_cosine(Vec3(0, 0, 1), glm::normalize(Vec3(0, 1, 1))), std::sqrt(0.5f));
    EXPECT_EQ(clamped_cosine(Vec3(0, 0, 1), Vec3(0, 0, -1)), 0.0f);
    EXPECT_EQ(clamped_cosine(Vec3(0, 0, 1.0001f), Vec3(0, 0, 1)), 1.0f);
    EXPECT_EQ(clamped_cosine(Vec3(0.0f), Vec3(0, 0, 1)), 0.0f);
    EXPECT_EQ(clamped_cosine(Vec3(kNaN, 0, 1), Vec3(0, 0, 1)), 0.0f);
    EXPECT_EQ(sanitize_normal(Vec3(kNaN, 0, 1)), Vec3(0.0f));
    EXPECT_EQ(sanitize_normal(Vec3(0, kInf, 0)), Vec3(0.0f));
    EXPECT_EQ(sanitize_normal(Vec3(0, 0.6f, 0.8f)), Vec3(0, 0.6f, 0.8f));
}

TEST(ToonSpecular, test01_power_and_threshold) {
    // Power 1: (N.E)^1 > t is N.E > t.
    EXPECT_TRUE(toon_specular(0.95f, 1.0f, 0.9f));
    EXPECT_FALSE(toon_specular(0.85f, 1.0f, 0.9f));
    // Power 40: 0.999^40 = 0.96077, 0.99^40 = 0.66897.
    EXPECT_TRUE(toon_specular(0.999f, 40.0f, 0.96f));
    EXPECT_FALSE(toon_specular(0.999f, 40.0f, 0.962f));
    EXPECT_FALSE(toon_specular(0.99f, 40.0f, 0.67f));
    EXPECT_TRUE(toon_specular(0.99f, 40.0f, 0.668f));
    // Power 1e4: 0.9999^1e4 = e^-1.00005 = 0.36786; 0.99^1e4 underflows a
    // float pow but not the log form (1e4 ln 0.99 = -100.5 > ln 1e-50).
    EXPECT_TRUE(toon_specular(0.9999f, 1e4f, 0.36f));
    EXPECT_FALSE(toon_specular(0.9999f, 1e4f, 0.37f));
    EXPECT_FALSE(toon_specular(0.99f, 1e4f, 1e-30f));
    // Power 0: (N.E)^0 = 1, above any threshold below 1, for any N.E > 0.
    EXPECT_TRUE(toon_specular(0.01f, 0.0f, 0.999f));
    EXPECT_FALSE(toon_specular(0.01f, 0.0f, 1.0f));
}

TEST(ToonSpecular, test02_threshold_zero_and_one_and_turned_away) {
    // Threshold 0: every pixel facing the eye, however large the power.
    EXPECT_TRUE(toon_specular(0.5f, 1e4f, 0.0f));
    EXPECT_TRUE(toon_specular(1e-6f, 40.0f, 0.0f));
    // Threshold 1: (N.E)^power <= 1, never above; also for N.E past 1.
    EXPECT_FALSE(toon_specular(1.0f, 40.0f, 1.0f));
    EXPECT_FALSE(toon_specular(1.0001f, 1.0f, 1.0f));
    EXPECT_TRUE(toon_specular_impossible(1.0f));
    EXPECT_FALSE(toon_specular_impossible(0.999f));
    // N.E <= 0 (the surface turned from the eye): never, even at power 0.
    EXPECT_FALSE(toon_specular(-0.5f, 0.0f, 0.0f));
    EXPECT_FALSE(toon_specular(0.0f, 0.0f, 0.0f));
    EXPECT_FALSE(toon_specular(kNaN, 1.0f, 0.0f));
}

TEST(ShadingLights, test01_the_scenes_own_or_the_default) {
    Scene scene;
    scene.meshes.push_back(Mesh{});
    scene.meshes[0].positions = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(0, 1, 0)};
    scene.meshes[0].indices = {0, 1, 2};
    scene.instances.push_back(Instance{});
    scene.materials.push_back(Material{});
    const std::vector<Light> fallback = shading_lights(scene);
    ASSERT_EQ(fallback.size(), 1u);
    EXPECT_EQ(fallback[0].direction, scene.default_light().direction);
    EXPECT_FALSE(has_point_light(fallback));
    Light point;
    point.type = Light::Type::Point;
    scene.lights = {Light{}, point};
    EXPECT_EQ(shading_lights(scene).size(), 2u);
    EXPECT_TRUE(has_point_light(shading_lights(scene)));
}

TEST(SurfaceAt, test01_orthographic_camera) {
    Camera camera;
    camera.type = Camera::Type::Orthographic;
    camera.ymag = 1.0f;
    camera.camera_to_world[3] = Vec4(0, 0, 10, 1);
    // 2 x 2 image, 2 units high: pixel (1, 0)'s centre is at x = 0.5, y = 0.5.
    const SurfaceSample s = surface_at(camera, 2, 2, 1, 0, 4.0f);
    ASSERT_TRUE(s.valid);
    EXPECT_NEAR(s.position.x, 0.5f, 1e-6f);
    EXPECT_NEAR(s.position.y, 0.5f, 1e-6f);
    EXPECT_NEAR(s.position.z, 6.0f, 1e-6f);
    EXPECT_EQ(s.eye, Vec3(0, 0, 1));
    EXPECT_FALSE(surface_at(camera, 2, 2, 0, 0, kInf).valid);
}

TEST(SpecularColorOf, test01_material_ids_and_fallback) {
    Scene scene;
    scene.materials.resize(2);
    scene.materials[1].specular_color = Vec3(0.2f, 0.4f, 0.6f);
    EXPECT_EQ(specular_color_of(scene, float(material_id(1))), Vec3(0.2f, 0.4f, 0.6f));
    EXPECT_EQ(specular_color_of(scene, float(material_id(0))), Vec3(1.0f));
    EXPECT_EQ(specular_color_of(scene, 0.0f), Vec3(1.0f));   // background
    EXPECT_EQ(specular_color_of(scene, 99.0f), Vec3(1.0f));  // unknown
    EXPECT_EQ(specular_color_of(scene, kNaN), Vec3(1.0f));
}

TEST(LightNormalMap, test01_two_pass_is_the_normal) {
    const Vec3 n = glm::normalize(Vec3(0.3f, -0.5f, 0.8f));
    const Vec3 c = light_normal_map(n, NormalMapMode::TwoPass);
    // I1 = (max(x,0), max(y,0), max(z,0)), I2 = (max(-x,0), ...): I1 - I2 = n exactly.
    EXPECT_EQ(c, n);
}

TEST(LightNormalMap, test02_the_three_forms_relate_as_the_paper_says) {
    const Vec3 normals[] = {Vec3(1, 0, 0), Vec3(0, -1, 0), glm::normalize(Vec3(-0.3f, 0.5f, -0.8f)),
                            glm::normalize(Vec3(0.6f, 0.0f, 0.8f))};
    for (const Vec3& n : normals) {
        const Vec3 two = light_normal_map(n, NormalMapMode::TwoPass);
        const Vec3 one = light_normal_map(n, NormalMapMode::OnePass);
        const Vec3 negative = light_normal_map(n, NormalMapMode::NegativeLights);
        EXPECT_EQ(negative, two);           // negative lights: two_pass in one pass
        EXPECT_EQ(one, glm::abs(two));      // one pass: I1 + I2 = |N|
        // I1 and I2 recovered from the two images: I1 = (one + two) / 2.
        EXPECT_EQ((one + two) * 0.5f, glm::max(n, Vec3(0.0f)));
        EXPECT_EQ((one - two) * 0.5f, glm::max(-n, Vec3(0.0f)));
    }
    EXPECT_EQ(light_normal_map(Vec3(-0.6f, 0.0f, 0.8f), NormalMapMode::OnePass), Vec3(0.6f, 0.0f, 0.8f));
}

TEST(LightNormalMap, test03_zero_and_na_n_normals) {
    for (auto mode : {NormalMapMode::TwoPass, NormalMapMode::OnePass, NormalMapMode::NegativeLights}) {
        EXPECT_EQ(light_normal_map(Vec3(0.0f), mode), Vec3(0.0f));
        EXPECT_EQ(light_normal_map(Vec3(kNaN, 0.6f, kInf), mode), Vec3(0.0f, 0.6f, 0.0f));
    }
    EXPECT_EQ(light_normal_map(Vec3(kNaN, -0.6f, 0.8f), NormalMapMode::OnePass), Vec3(0.0f, 0.6f, 0.8f));
    EXPECT_EQ(light_normal_map(Vec3(kNaN, -0.6f, 0.8f), NormalMapMode::TwoPass), Vec3(0.0f, -0.6f, 0.8f));
}

TEST(LightNormalMap, test04_mode_names) {
    EXPECT_EQ(parse_normal_map_mode("two_pass"), NormalMapMode::TwoPass);
    EXPECT_EQ(parse_normal_map_mode("one_pass"), NormalMapMode::OnePass);
    EXPECT_EQ(parse_normal_map_mode("negative_lights"), NormalMapMode::NegativeLights);
    EXPECT_EQ(normal_map_mode_names().size(), 3u);
    try {
        parse_normal_map_mode("three_pass", "mode");
        FAIL() << "no error";
    } catch (const Error& e) {
        EXPECT_EQ(std::string(e.what()), "mode: 'three_pass' is not one of 'two_pass', 'one_pass', 'negative_lights'");
    }
}
