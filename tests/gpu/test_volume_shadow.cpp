// The volumes' shadow (step 12, optics/volume_shadow.h) in the image: a uniform deck over the ground
// plane and over a flat terrain, the sun overhead and slanted: under it the ground shows exactly
// exp(-tau) of its sunlit radiance (no sky light here), tau = k x thickness / sin(elevation), beyond it
// the full sun, and the shadow's edge where the sun's rays leave the deck; against the closed form and
// against the CPU reference (a ray to the sun through the deck's tets from every hit). And a cloud under
// another one: its radiance pass sees the deck's depth at every vertex, as the CPU twin does.
#include "gpu_test.h"

#include "../optics/box_mesh.h"

#include "core/camera.h"
#include "optics/lighting.h"
#include "optics/reference.h"
#include "optics/volume_shadow.h"
#include "render/renderer.h"
#include "render/volume_renderer.h"
#include "volume/procedural_volume.h"

#include <cmath>
#include <functional>
#include <filesystem>
#include <fstream>

using namespace nebel;
namespace fs = std::filesystem;

namespace {

constexpr double kDeckK = 0.625;  // 2 m thick: tau = 1.25 overhead, exp(-1.25) = 0.287

// A uniform deck 40 x 2 x 40 m (1 m voxels) at heights [10, 12] over x, z in [-20, 20].
LatticeMesh deckMesh() {
  return test::makeBox({41, 3, 41}, [](glm::ivec3) { return 1.0f; },
                       glm::translate(glm::dmat4(1.0), glm::dvec3(-20.0, 10.0, -20.0)));
}

// The camera under the deck, looking down at the ground (the deck out of view): x, z in about
// [-30, 30] x [-52, 4] of the ground in the image.
SceneDesc deckScene(double elevationDeg) {
  SceneDesc s;
  s.image.width = 64;
  s.image.height = 48;
  s.camera.position = {0.0, 9.0, 12.0};
  s.camera.lookAt = {0.0, 0.0, -5.0};
  s.camera.fovYDeg = 40.0;
  s.camera.nearMetres = 0.5;
  s.camera.farMetres = 500.0;
  s.ground.enabled = true;
  s.ground.checkerMetres = 0.0;
  s.sun.enabled = true;
  const double e = elevationDeg * M_PI / 180.0;
  s.sun.direction = glm::vec3(0.0f, float(std::sin(e)), float(-std::cos(e)));  // towards -z
  s.sun.intensity = 2.0f;
  s.ambient = glm::vec3(0.0f);
  VolumeDesc v;
  v.optics = VolumeOptics::Cloud;
  v.cloudExtinction = kDeckK;
  s.volumes.push_back(v);
  return s;
}

class VolumeShadowPixels : public test::GpuTest {
 protected:
  // The ground (at y = 0) seen in pixel (x, y) of s's camera: in the deck's full shadow (1), out of it
  // (0), or too near its edge to say (-1: a map column, 0.35 m across the sun, and a pixel either side).
  static int shadowClass(const SceneDesc& s, const Camera& cam, int x, int y, glm::dvec3& p) {
    const glm::dvec3 d = cam.rayDirection(x + 0.5, y + 0.5);
    if (!(d.y < 0.0)) return -1;
    p = cam.eye + (-cam.eye.y / d.y) * d;
    const glm::dvec3 sun = glm::normalize(glm::dvec3(s.sun.direction));
    const glm::dvec3 pixelFoot = cam.eye + (-cam.eye.y / cam.rayDirection(x + 1.5, y + 1.5).y) * cam.rayDirection(x + 1.5, y + 1.5);
    // One column of the default 256 across the deck's 40 m (and its 2 m across a slanted sun) is under
    // 0.17 m, 0.17 / sin(e) along the ground; a pixel's footprint either side of its centre.
    const double margin = 0.17 / sun.y + glm::length(pixelFoot - p);
    // The sun's ray from p crosses the deck's bottom and top at these horizontal points.
    const glm::dvec2 h(sun.x / sun.y, sun.z / sun.y);
    const glm::dvec2 bottom = glm::dvec2(p.x, p.z) + 10.0 * h, top = glm::dvec2(p.x, p.z) + 12.0 * h;
    auto inside = [&](glm::dvec2 q, double m) { return std::abs(q.x) < 20.0 - m && std::abs(q.y) < 20.0 - m; };
    auto outside = [&](glm::dvec2 q, double m) { return std::abs(q.x) > 20.0 + m || std::abs(q.y) > 20.0 + m; };
    if (inside(bottom, margin) && inside(top, margin)) return 1;
    if (outside(bottom, margin) && outside(top, margin)) return 0;
    return -1;
  }

  void checkDeck(SceneDesc s, double elevationDeg, const char* what) {
    const std::vector<LatticeMesh> meshes{deckMesh()};
    const ImageRGBA got = test::renderGpu(*ctx, s, nullptr, meshes);
    const Camera cam = Camera::fromDesc(s.camera, s.image.width, s.image.height);
    const double sinE = std::sin(elevationDeg * M_PI / 180.0);
    const double lit = double(s.terrain.enabled ? s.terrain.albedo.r : s.ground.albedo.r) * s.sun.intensity * sinE;
    const double shadowed = lit * std::exp(-kDeckK * 2.0 / sinE);
    size_t inShadow = 0, inSun = 0;
    double worst = 0.0;
    for (int y = 0; y < s.image.height; ++y)
      for (int x = 0; x < s.image.width; ++x) {
        glm::dvec3 p;
        const int c = shadowClass(s, cam, x, y, p);
        if (c < 0) continue;
        const double want = c == 1 ? shadowed : lit;
        (c == 1 ? inShadow : inSun)++;
        worst = std::max(worst, std::abs(got.at(x, y)[0] - want) / want);
      }
    EXPECT_GT(inShadow, 300u) << what;
    EXPECT_GT(inSun, 100u) << what;
    EXPECT_LT(worst, 1e-4) << what << ": the closed form exp(-k h / sin e) (the issue's bound: 1%)";
    // The reference: the same but near the edge (its exact shadow rays against the map's columns).
    const ImageRGBA ref = renderReference(s, meshes);
    const ImageDiff e = compareImages(got, ref, 2.0 / 255.0);
    EXPECT_LE(e.pixelsOver, size_t(2 * s.image.width)) << what << ": max " << e.maxAbs;
    if (HasFailure()) test::writeDiff(std::string("volume-shadow-") + what, got, ref);
    std::printf("%s: %zu px in the shadow, %zu in the sun; closed form: worst relative %.2e (ratio %.4f, exp(-tau) %.4f); reference: max %.2e, rms %.2e, %zu px over 2/255\n",
                what, inShadow, inSun, worst, shadowed / lit, std::exp(-kDeckK * 2.0 / sinE), e.maxAbs, e.rms, e.pixelsOver);
  }

  // A small cloud (k 0.1, albedo 0.8, 4 x 2 x 4 m at heights [3, 5]) added to s under `deck` and seen
  // from below, one frame rendered: its radiance pass's output, the CPU twin's g with the renderer's
  // maps (`withMaps` sets them on the twin's params), the twin's without them, and the worst relative
  // difference of the GPU's g from the twin's.
  struct CloudUnderDeck {
    LatticeMesh small;
    std::vector<glm::vec4> got;
    std::vector<glm::vec3> want, free;
    double worst = 0.0;
  };
  CloudUnderDeck cloudUnderDeck(SceneDesc s, LatticeMesh deck, size_t sunMaps, size_t skyMaps,
                                const std::function<void(const Renderer&, LightingParams&)>& withMaps) {
    s.camera.position = {0.0, 2.0, 30.0};
    s.camera.lookAt = {0.0, 6.0, 0.0};
    VolumeDesc v = s.volumes[0];
    v.cloudExtinction = 0.1;
    v.albedo = glm::vec3(0.8f);
    s.volumes.push_back(v);
    CloudUnderDeck c;
    c.small = test::makeBox({5, 3, 5}, [](glm::ivec3) { return 1.0f; },
                            glm::translate(glm::dmat4(1.0), glm::dvec3(-2.0, 3.0, -2.0)));
    const std::vector<LatticeMesh> meshes{std::move(deck), c.small};
    Renderer r(*ctx, s, s.image.width, s.image.height, meshes);
    EXPECT_EQ(r.volumeShadows().maps.size(), sunMaps);
    EXPECT_EQ(r.skyShadows().mapCount(), skyMaps);
    FrameStats stats;
    r.renderFrame(s.camera, stats);
    LightingParams lit = cloudLighting(s, s.volumes[1]);
    withMaps(r, lit);
    lit.shadowSelf = 1;
    c.want = computeVertexRadiance(c.small, lit);
    c.free = computeVertexRadiance(c.small, cloudLighting(s, s.volumes[1]));
    c.got = r.volume(1).readRadiance();
    EXPECT_EQ(c.got.size(), c.want.size());
    for (size_t k = 0; k < std::min(c.got.size(), c.want.size()); ++k)
      for (int ch = 0; ch < 3; ++ch)
        c.worst = std::max(c.worst, std::abs(double(c.got[k][ch]) - c.want[k][ch]) / (1e-3 + c.want[k][ch]));
    return c;
  }
};

}  // namespace

TEST_F(VolumeShadowPixels, ADeckDimsTheGroundToExpMinusTauUnderAnOverheadSun) { checkDeck(deckScene(90.0), 90.0, "overhead"); }

TEST_F(VolumeShadowPixels, ASlantedSunShiftsTheShadowAndLengthensItsPath) { checkDeck(deckScene(50.0), 50.0, "slanted"); }

// The same deck over a flat terrain (every grid height 0): terrain.frag samples the maps as ground.frag does.
TEST_F(VolumeShadowPixels, TheTerrainReceivesTheShadowToo) {
  const fs::path dir = fs::temp_directory_path() / ("nebel_volume_shadow_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  {
    std::ofstream f(dir / "flat.pgm", std::ios::binary);
    f << "P5\n33 33\n255\n" << std::string(33 * 33, '\0');
  }
  SceneDesc s = deckScene(50.0);
  s.ground.enabled = false;
  s.terrain.enabled = true;
  s.terrain.heightMap = dir / "flat.pgm";
  s.terrain.sizeMetres = {200.0, 200.0};
  s.terrain.heightScale = 10.0;
  checkDeck(s, 50.0, "terrain");
  // quality.shadow_map 0: no shadow.
  s.quality.shadowMap = 0;
  const ImageRGBA off = test::renderGpu(*ctx, s, nullptr, {deckMesh()});
  const Camera cam = Camera::fromDesc(s.camera, s.image.width, s.image.height);
  glm::dvec3 p;
  for (int y = 0; y < s.image.height; ++y)
    for (int x = 0; x < s.image.width; ++x)
      if (shadowClass(s, cam, x, y, p) == 1) ASSERT_NEAR(off.at(x, y)[0], s.terrain.albedo.r * 2.0 * std::sin(50.0 * M_PI / 180.0), 1e-5);
  fs::remove_all(dir);
}

// A cloud 5 m below the deck: each of its vertices sees the deck's depth towards the sun in its
// radiance pass, as the CPU twin computes it from the same maps (the twins' usual 1e-3), and is
// darker than without the deck by exp(-tau_deck) in its single-scattering term.
TEST_F(VolumeShadowPixels, ACloudUnderTheDeckIsLitThroughIt) {
  const CloudUnderDeck c = cloudUnderDeck(deckScene(90.0), deckMesh(), 2, 0,
                                          [](const Renderer& r, LightingParams& lit) { lit.volumeShadows = &r.volumeShadows(); });
  ASSERT_EQ(c.got.size(), c.want.size());
  for (size_t k = 0; k < c.got.size(); ++k) {
    EXPECT_LT(c.want[k].x, c.free[k].x * 0.5) << "the deck's shadow (tau 1.25 overhead)";
    // The sun's transmittance the pass writes: exp(-(own + deck)).
    const double own = 0.1 * (2 - c.small.vertexLattice[k].y);
    EXPECT_NEAR(c.got[k].a, std::exp(-(own + 1.25)), 2e-6) << k;
  }
  EXPECT_LT(c.worst, 1e-3) << "GPU g against the CPU twin";
  std::printf("cloud under the deck: GPU g within %.2e of the CPU twin\n", c.worst);
}

namespace {

// The sky's occlusion: a deck 400 m wide (10 m voxels across, 1 m up), 2 m thick at heights [10, 12],
// k = 0.625 (vertical tau 1.25), no sun, a uniform sky of radiance 1; the camera under it looks down at
// the ground.
LatticeMesh wideDeckMesh() {
  return test::makeBox({41, 3, 41}, [](glm::ivec3) { return 1.0f; },
                       glm::translate(glm::dmat4(1.0), glm::dvec3(-200.0, 10.0, -200.0)) *
                           glm::scale(glm::dmat4(1.0), glm::dvec3(10.0, 1.0, 10.0)));
}

SceneDesc skyDeckScene() {
  SceneDesc s = deckScene(90.0);
  s.sun.enabled = false;
  s.ambient = glm::vec3(1.0f);
  return s;
}

}  // namespace

// Under the deck's middle every sky direction's ray crosses its top and bottom (the lowest, 85 degrees
// from the zenith, 143 m off at 12 m up), so the ground shows albedo x V with the closed form
// V = 1 - sum_k c_k (1 - exp(-tau / cos w_k)) = 0.156 (2 E_3(1.25) = 0.157: CPU test
// SkyShadows.ADeckOccludes...), within float rounding, on the ground plane and on a flat terrain alike
// (both read the surfaces' visibility grid); against the reference's exact rays along the same
// directions 0 pixels over 2/255; quality.sky_map 0: the sky unoccluded (albedo x 1).
TEST_F(VolumeShadowPixels, TheGroundUnderADeckSeesTheSkyThroughIt) {
  const fs::path dir = fs::temp_directory_path() / ("nebel_sky_shadow_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  {
    std::ofstream f(dir / "flat.pgm", std::ios::binary);
    f << "P5\n33 33\n255\n" << std::string(33 * 33, '\0');
  }
  for (bool terrain : {false, true}) {
    SceneDesc s = skyDeckScene();
    const char* what = terrain ? "terrain" : "ground";
    if (terrain) {
      s.ground.enabled = false;
      s.terrain.enabled = true;
      s.terrain.heightMap = dir / "flat.pgm";
      s.terrain.sizeMetres = {200.0, 200.0};
      s.terrain.heightScale = 10.0;
    }
    const double albedo = terrain ? s.terrain.albedo.r : s.ground.albedo.r;
    const std::vector<LatticeMesh> meshes{wideDeckMesh()};
    Renderer r(*ctx, s, s.image.width, s.image.height, meshes);
    ASSERT_TRUE(r.volumeShadows().empty()) << "no sun: no sun map";
    ASSERT_EQ(r.skyShadows().mapCount(), 6u);
    ASSERT_FALSE(r.skyVisibility().empty());
    const ImageRGBA got = test::renderGpu(*ctx, s, nullptr, meshes);
    double want = 1.0;
    for (size_t k = 0; k < 6; ++k) want -= r.skyShadows().weights[k] * -std::expm1(-1.25 / r.skyShadows().directions[k].y);
    want *= albedo;
    const Camera cam = Camera::fromDesc(s.camera, s.image.width, s.image.height);
    size_t inside = 0;
    double worst = 0.0;
    for (int y = 0; y < s.image.height; ++y)
      for (int x = 0; x < s.image.width; ++x) {
        const glm::dvec3 d = cam.rayDirection(x + 0.5, y + 0.5);
        if (!(d.y < 0.0)) continue;
        const glm::dvec3 p = cam.eye + (-cam.eye.y / d.y) * d;
        if (std::abs(p.x) > 45.0 || std::abs(p.z) > 45.0) continue;  // 200 - 143 - a map column (6.5 m) and more
        ++inside;
        worst = std::max(worst, std::abs(got.at(x, y)[0] - want) / want);
      }
    EXPECT_GT(inside, 1000u) << what;
    EXPECT_LT(worst, 1e-4) << what << ": the closed form of the quadrature";
    const ImageRGBA ref = renderReference(s, meshes);
    const ImageDiff e = compareImages(got, ref, 2.0 / 255.0);
    EXPECT_EQ(e.pixelsOver, 0u) << what << ": max " << e.maxAbs;
    if (HasFailure()) test::writeDiff(std::string("sky-shadow-deck-") + what, got, ref);
    SceneDesc off = s;
    off.quality.skyMap = 0;
    const ImageRGBA free = test::renderGpu(*ctx, off, nullptr, meshes);
    EXPECT_NEAR(free.at(32, 40)[0], albedo, 1e-6) << what << ": sky_map 0: unoccluded";
    std::printf("sky through the deck, %s: %zu px, worst %.2e of the closed form %.4f (unoccluded %.4f); reference max %.2e, rms %.2e\n",
                what, inside, worst, want, albedo, e.maxAbs, e.rms);
  }
  fs::remove_all(dir);
}

// A cloud under the wide deck, sky only: its radiance pass adds the deck's depth along each sky
// direction (binding 4, after the sun's) to its own, as the CPU twin does with the same maps (the
// twins' usual 1e-3); it is darker than without the deck.
TEST_F(VolumeShadowPixels, ACloudUnderTheDeckSeesTheSkyThroughIt) {
  const CloudUnderDeck c = cloudUnderDeck(skyDeckScene(), wideDeckMesh(), 0, 12,
                                          [](const Renderer& r, LightingParams& lit) { lit.skyShadows = &r.skyShadows(); });
  ASSERT_EQ(c.got.size(), c.want.size());
  for (size_t k = 0; k < c.got.size(); ++k) EXPECT_LT(c.want[k].x, c.free[k].x * 0.5) << "the deck's occlusion of the sky";
  EXPECT_LT(c.worst, 1e-3) << "GPU g against the CPU twin";
  std::printf("cloud under the deck, sky only: GPU g within %.2e of the CPU twin\n", c.worst);
}

// A dense cumulus's shadow on the ground plane (scenes/accuracy/cumulus.json at its 256 x 192: the
// shadow's edge ~5 km from the eye, seen at ~23 degrees) against the reference, whose shadow rays
// integrate the mesh's Kuhn-linear field: the maps integrate that field too (volume_shadow.h), so what
// is left is their column spacing. Before session 15 they took the trilinear field of the same vertex
// values, which differs at the cloud's edge, and 48 edge pixels were up to 0.27 too dark (the same at
// shadow_map 2048). Measured now: max 0.037 at the default 256 columns, 0.0079 at 1024 (one pixel just
// over 2/255; rms 1.2e-4).
TEST_F(VolumeShadowPixels, ACumulusShadowsTheGroundAsTheReferenceDoes) {
  const fs::path file = fs::path(NEBEL_SOURCE_DIR) / "scenes" / "accuracy" / "cumulus.json";
  for (int columns : {256, 1024}) {
    SceneDesc s = loadScene(file, {"quality.shadow_map=" + std::to_string(columns)});
    std::vector<LatticeMesh> meshes;
    for (const VolumeDesc& v : s.volumes) meshes.push_back(loadSceneVolume(v, meshes.size()));
    const ImageRGBA got = test::renderGpu(*ctx, s, nullptr, meshes);
    const ImageRGBA want = renderReference(s, meshes);
    const test::ImageDiff d = test::compareImages(got, want, 2.0 / 255.0);
    std::printf("cumulus's shadow, %d columns: max %.2e (%zu pixels over 2/255), rms %.2e\n", columns, d.maxAbs,
                d.pixelsOver, d.rms);
    EXPECT_EQ(d.nonFinite, 0u);
    EXPECT_LE(d.maxAbs, columns == 256 ? 0.06 : 0.012) << columns;
    EXPECT_LE(d.rms, 1e-3) << columns;
    if (HasFailure()) test::writeDiff("cumulus-shadow-" + std::to_string(columns), got, want);
  }
}
