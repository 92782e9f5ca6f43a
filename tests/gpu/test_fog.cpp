// PCP ground fog against its closed form: a uniform layer over flat ground adds emission x (the path
// length inside the layer) to every pixel, seen from above the layer and from inside it, and from
// beside the map (through its border walls), and fog behind an opaque hill is hidden; every pcp
// method the same. Extra fog layers (fog.layers: a base of their own, never drawn, and
// their own LOD) against the same closed form, seen from below, from inside and from above.
#include "gpu_test.h"
#include "volume_scenes.h"

#include "core/camera.h"
#include "core/enum_names.h"
#include "optics/reference.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <fstream>

using namespace nebel;
namespace fs = std::filesystem;

namespace {

void writePgm(const fs::path& p, int n, int value) {
  std::ofstream out(p, std::ios::binary);
  out << "P5\n" << n << " " << n << "\n255\n";
  for (int i = 0; i < n * n; ++i) out.put(char(value));
}

// A box of value 1 from boxMesh as a uniform medium of emission e and extinction rho inside [lo, hi],
// method exact. The mesh has a margin of one voxel where s falls to 0 outside the active box: transfer
// functions that are 0 below s = 1 - 1e-3 leave the box [lo, hi] as the medium (the margin adds at most
// 1e-3 of a voxel at half the medium's strength, 1e-2 m of a path of ~100 m: 1e-4; and float rounding
// of s, ~1e-7, changes e(s) by 1e-4 of itself on that slope).
VolumeDesc uniformBox(glm::vec3 e, float rho) {
  VolumeDesc v;
  v.file = "in-memory";
  v.emission.knots = {0.0f, 1.0f - 1e-3f, 1.0f};
  v.emission.values = {glm::vec3(0.0f), glm::vec3(0.0f), e};
  v.absorption.knots = {0.0f, 1.0f - 1e-3f, 1.0f};
  v.absorption.values = {0.0f, 0.0f, rho};
  v.method = VolumeMethod::Exact;
  return v;
}

// The largest relative difference of any colour channel of `got` from `want`, over all pixels.
double maxRelativeError(const ImageRGBA& got, const ImageRGBA& want) {
  double maxRel = 0.0;
  for (int y = 0; y < got.height; ++y)
    for (int x = 0; x < got.width; ++x)
      for (int c = 0; c < 3; ++c)
        maxRel = std::max(maxRel, std::abs(double(got.at(x, y)[c]) - want.at(x, y)[c]) / want.at(x, y)[c]);
  return maxRel;
}

class Fog : public test::GpuTest {
 protected:
  void SetUp() override {
    test::GpuTest::SetUp();
    dir = fs::temp_directory_path() / ("nebel-fog-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    writePgm(dir / "flat.pgm", 17, 0);
    writePgm(dir / "fog.pgm", 17, 255);
    writePgm(dir / "base.pgm", 17, 255);
  }
  void TearDown() override {
    fs::remove_all(dir);
    test::GpuTest::TearDown();
  }

  // Flat terrain y = 0 over 20 km, a uniform 10 m fog layer (thickness_scale 10), camera looking down
  // 35 degrees so every pixel's ray meets the ground inside the terrain.
  SceneDesc scene(double eyeHeight, bool fog, FogMethod method = FogMethod::Pcp) {
    SceneDesc s;
    s.image.width = 64;
    s.image.height = 48;
    s.camera.position = {0.0, eyeHeight, 0.0};
    s.camera.lookAt = {0.0, eyeHeight - std::tan(35.0 * M_PI / 180.0), -1.0};
    s.camera.fovYDeg = 40.0;
    s.camera.nearMetres = 0.05;
    s.camera.farMetres = 50000.0;
    s.terrain.enabled = true;
    s.terrain.heightMap = dir / "flat.pgm";
    s.terrain.sizeMetres = {20000.0, 20000.0};
    s.terrain.heightScale = 100.0;
    s.fog.enabled = fog;
    s.fog.thicknessMap = dir / "fog.pgm";
    s.fog.thicknessScale = 10.0;
    s.fog.emission = {0.01f, 0.02f, 0.03f};
    s.fog.method = method;
    // The media's mixing is what these tests measure: the terrain lit by the whole sky whatever lies
    // above it (the volumes' occlusion of the sky has its own tests in test_volume_shadow.cpp; its grid
    // differs from the reference's exact rays by up to 3.1e-3 along the edges of a box's sky shadow).
    s.quality.skyMap = 0;
    return s;
  }

  // Renders with and without fog; checks that the fog adds emission x path length L in the layer
  // (between the near and the far plane: farMetres > 0 moves the far plane into the layer). With
  // absorption rho (method preintegrated) the ground behind is attenuated by T = exp(-rho L) and the
  // fog adds e / rho (1 - T). `image`: the image with fog.
  void expectClosedForm(double eyeHeight, FogMethod method = FogMethod::Pcp, double farMetres = 0.0,
                        float absorption = 0.0f, ImageRGBA* image = nullptr) {
    SceneDesc with = scene(eyeHeight, true, method), without = scene(eyeHeight, false);
    with.fog.absorption = absorption;
    if (farMetres > 0.0) with.camera.farMetres = without.camera.farMetres = farMetres;
    FrameStats stats;
    ImageRGBA a = test::renderGpu(*ctx, with, &stats);
    ImageRGBA b = test::renderGpu(*ctx, without);
    EXPECT_GT(stats.prisms, 0u);
    Camera cam = Camera::fromDesc(with.camera, with.image.width, with.image.height);
    double maxRel = 0.0;
    for (int y = 0; y < a.height; ++y)
      for (int x = 0; x < a.width; ++x) {
        glm::dvec3 ray = cam.rayDirection(x + 0.5, y + 0.5);
        glm::dvec3 d = glm::normalize(ray);
        ASSERT_LT(d.y, 0.0);
        // The layer lies between y = 0 and y = 10; rays start at the near plane (planar depth `near`,
        // at distance near x |ray| along the ray), which matters only with the eye inside the layer.
        double t0 = std::max(eyeHeight - 10.0, 0.0) / -d.y, t1 = eyeHeight / -d.y;  // distances along the ray
        t0 = std::max(t0, with.camera.nearMetres * glm::length(ray));
        t1 = std::min(t1, with.camera.farMetres * glm::length(ray));
        double length = std::max(t1 - t0, 0.0);  // 0: the fog lies beyond the far plane
        const double rho = absorption, T = std::exp(-rho * length);
        for (int c = 0; c < 3; ++c) {
          double e = with.fog.emission[c];
          double want = (rho > 0.0 ? e / rho * (1.0 - T) : e * length) - (1.0 - T) * double(b.at(x, y)[c]);
          double got = double(a.at(x, y)[c]) - double(b.at(x, y)[c]);
          ASSERT_TRUE(std::isfinite(got));
          // Relative to the path, at least 1 m of it.
          maxRel = std::max(maxRel, std::abs(got - want) / (with.fog.emission[c] * std::max(length, 1.0)));
        }
      }
    // Float: the plane intersections and the subtraction of two radiances of ~1 lose ~1e-6 relative.
    // Preintegrated adds the table's interpolation along its log1p l axis (1024 texels over 28 km:
    // ~1e-5 relative, measured below) and the tets' own plane intersections (as the volumes' 1e-5).
    EXPECT_LT(maxRel, 1e-3) << "eye height " << eyeHeight << ", method " << int(method);
    std::printf("fog eye %.1f m, method %d, far %.0f m, absorption %g: max relative error %.2e, %llu prisms\n",
                eyeHeight, int(method), with.camera.farMetres, double(absorption), maxRel,
                (unsigned long long)stats.prisms);
    if (image) *image = std::move(a);
  }
  fs::path dir;
};

}  // namespace

TEST_F(Fog, UniformLayerSeenFromAbove) { expectClosedForm(50.0); }

TEST_F(Fog, UniformLayerSeenFromInside) { expectClosedForm(4.0); }

// The far plane (planar depth 75 m) cuts the layer: rays that leave the fog beyond it add the part
// before it, and what they crossed nearer is kept (pcp's exits beyond the far plane are drawn with a
// clamped depth, so the sum of signed depths still closes).
TEST_F(Fog, FarPlaneInsideTheLayer) {
  for (FogMethod method : {FogMethod::Pcp, FogMethod::PcpPrisms, FogMethod::PcpMultipass}) expectClosedForm(50.0, method, 75.0);
}

// The per-prism one-pass form (what pcp is with haze).
TEST_F(Fog, PrismsSeenFromAbove) { expectClosedForm(50.0, FogMethod::PcpPrisms); }

TEST_F(Fog, PrismsSeenFromInside) { expectClosedForm(4.0, FogMethod::PcpPrisms); }

// The seed's multipass scheme in float (signed depths, then colour) gives the same closed form;
// from inside the layer the near plane clips the entries, which the count of signs corrects.
TEST_F(Fog, MultipassSeenFromAbove) { expectClosedForm(50.0, FogMethod::PcpMultipass); }

TEST_F(Fog, MultipassSeenFromInside) { expectClosedForm(4.0, FogMethod::PcpMultipass); }

// Preintegrated (each prism as 3 tets in the volume engine), without absorption: the same closed form
// as pcp, and the same image as pcp to within both methods' error (1e-3 of the path's radiance each).
TEST_F(Fog, PreintegratedWithoutAbsorptionIsPcp) {
  for (double eye : {50.0, 4.0}) {
    ImageRGBA pre;
    expectClosedForm(eye, FogMethod::Preintegrated, 0.0, 0.0f, &pre);
    ImageRGBA pcp = test::renderGpu(*ctx, scene(eye, true, FogMethod::Pcp));
    double maxDiff = 0.0;
    for (int y = 0; y < pre.height; ++y)
      for (int x = 0; x < pre.width; ++x)
        for (int c = 0; c < 3; ++c) maxDiff = std::max(maxDiff, double(std::abs(pre.at(x, y)[c] - pcp.at(x, y)[c])));
    // The longest path in view is ~10 m / sin(15 deg) = 39 m: 2e-3 of e x 39 m is 2.3e-3 at e = 0.03.
    EXPECT_LT(maxDiff, 2e-3 * 0.03 * 39.0) << "eye " << eye;
    std::printf("preintegrated against pcp, eye %.0f m, absorption 0: max difference %.2e\n", eye, maxDiff);
  }
}

// With absorption the ground behind the fog is attenuated and the fog itself saturates at e / rho:
// the closed form e / rho (1 - exp(-rho L)) + exp(-rho L) x ground, seen from above and from inside;
// pcp (emission only) gives a different image, which is what the seed's comparison shows.
TEST_F(Fog, PreintegratedWithAbsorption) {
  const float rho = 0.2f;  // per metre: optical depth 3.5 across the layer at 35 degrees
  for (double eye : {50.0, 4.0}) {
    ImageRGBA pre;
    expectClosedForm(eye, FogMethod::Preintegrated, 0.0, rho, &pre);
    ImageRGBA pcp = test::renderGpu(*ctx, scene(eye, true, FogMethod::Pcp));
    double maxDiff = 0.0;
    for (int y = 0; y < pre.height; ++y)
      for (int x = 0; x < pre.width; ++x)
        for (int c = 0; c < 3; ++c) maxDiff = std::max(maxDiff, double(std::abs(pre.at(x, y)[c] - pcp.at(x, y)[c])));
    // From above every ray crosses >= 10 m of fog: e L - e / rho (1 - T) >= 0.03 x (10 - 5 (1 - e^-2)) = 0.17
    // in blue, less the ground's attenuation; from inside >= 4 m: 0.03 x (4 - 5 (1 - e^-0.8)) = 0.04.
    EXPECT_GT(maxDiff, 0.02) << "absorption changes the image, eye " << eye;
    std::printf("preintegrated against pcp, eye %.0f m, absorption %g: max difference %.2e\n", eye, double(rho), maxDiff);
  }
}

// MIP: every pixel that sees the 10 m layer shows max(behind, emission x 10) per channel.
TEST_F(Fog, MaximumIntensityOfAUniformLayer) {
  SceneDesc s = scene(50.0, true, FogMethod::Mip);
  ImageRGBA a = test::renderGpu(*ctx, s);
  ImageRGBA b = test::renderGpu(*ctx, scene(50.0, false));
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x)
      for (int c = 0; c < 3; ++c)
        ASSERT_NEAR(a.at(x, y)[c], std::max(b.at(x, y)[c], s.fog.emission[c] * 10.0f), 1e-5) << x << "," << y;
}

// From beside the map, 30 m beyond its +x edge, looking back at it 10 degrees down: the ground fog,
// displaced 2 m (the slab 2 <= y <= 12 over the 20 km map), is entered through the wall on the map's
// border, left through its bottom (the terrain y = 0 lies 2 m lower) or its top; rays above it miss.
TEST_F(Fog, UniformLayerSeenThroughTheMapBorder) {
  for (FogMethod method : {FogMethod::Pcp, FogMethod::PcpPrisms, FogMethod::PcpMultipass}) {
    SceneDesc with = scene(8.0, true, method);
    with.camera.position = {10030.0, 8.0, 0.0};
    with.camera.lookAt = {0.0, 8.0 - 10030.0 * std::tan(10.0 * M_PI / 180.0), 0.0};
    with.fog.displaceMetres = 2.0;
    SceneDesc without = with;
    without.fog.enabled = false;
    FrameStats stats;
    ImageRGBA a = test::renderGpu(*ctx, with, &stats);
    ImageRGBA b = test::renderGpu(*ctx, without);
    Camera cam = Camera::fromDesc(with.camera, with.image.width, with.image.height);
    const glm::dvec3 lo(-10000.0, 2.0, -10000.0), hi(10000.0, 12.0, 10000.0);
    double maxErr = 0.0;
    int crossing = 0;
    for (int y = 0; y < a.height; ++y)
      for (int x = 0; x < a.width; ++x) {
        glm::dvec3 ray = cam.rayDirection(x + 0.5, y + 0.5);
        glm::dvec3 d = glm::normalize(ray);
        // The ray's length in the box, from the near plane on (the terrain lies below the box).
        double t0 = with.camera.nearMetres * glm::length(ray), t1 = 1e30;
        for (int k = 0; k < 3; ++k) {
          if (d[k] == 0.0) continue;  // never: the camera's rays are oblique to every axis here
          double ta = (lo[k] - cam.eye[k]) / d[k], tb = (hi[k] - cam.eye[k]) / d[k];
          t0 = std::max(t0, std::min(ta, tb));
          t1 = std::min(t1, std::max(ta, tb));
        }
        double length = std::max(t1 - t0, 0.0);
        crossing += length > 1.0;
        for (int c = 0; c < 3; ++c) {
          double got = double(a.at(x, y)[c]) - double(b.at(x, y)[c]);
          ASSERT_TRUE(std::isfinite(got));
          // Relative to the path, at least 1 m of it (rays that miss the box get nothing).
          maxErr = std::max(maxErr, std::abs(got - with.fog.emission[c] * length) / (with.fog.emission[c] * std::max(length, 1.0)));
        }
      }
    EXPECT_GT(crossing, a.width * a.height / 4) << "the view crosses the border wall";
    EXPECT_LT(crossing, a.width * a.height) << "and rays above the layer miss it";
    // As the closed forms above: float plane intersections at depths of ~50 m, ~1e-6 relative.
    EXPECT_LT(maxErr, 1e-3) << "method " << int(method);
    std::printf("fog through the map border, method %d: max relative error %.2e, %d of %d pixels cross it\n", int(method),
                maxErr, crossing, a.width * a.height);
  }
}

TEST_F(Fog, FogBehindAGroundPlaneAboveItIsHidden) {
  SceneDesc s = scene(50.0, true);
  s.ground.enabled = true;  // an opaque plane at y = 20 hides the fog layer below it entirely
  s.ground.heightMetres = 20.0;
  ImageRGBA a = test::renderGpu(*ctx, s);
  s.fog.enabled = false;
  ImageRGBA b = test::renderGpu(*ctx, s);
  for (size_t i = 0; i < a.pixels.size(); ++i) ASSERT_EQ(a.pixels[i], b.pixels[i]);
}

// An extra layer: base flat at h0 = 30 m (a map of 255s x height_scale 30), displaced 5 m, uniform
// 10 m thick: the slab 35 <= y <= 45, over the flat terrain y = 0; its base is not drawn.
namespace {

constexpr double kLayerBottom = 35.0, kLayerTop = 45.0;

class FogLayers : public Fog {
 protected:
  SceneDesc layerScene(double eyeHeight, double pitchDeg, bool groundFog, FogMethod layerMethod = FogMethod::Pcp) {
    SceneDesc s = scene(eyeHeight, groundFog);
    s.camera.lookAt = {0.0, eyeHeight + std::tan(pitchDeg * M_PI / 180.0), -1.0};
    s.fog.enabled = true;
    if (!groundFog) s.fog.thicknessMap.clear();  // the layer alone
    FogLayerDesc l;
    l.name = "sky";
    l.baseIsTerrain = false;
    l.baseHeightMap = dir / "base.pgm";
    l.baseHeightScale = 30.0;
    l.thicknessMap = dir / "fog.pgm";
    l.thicknessScale = 10.0;
    l.displaceMetres = 5.0;
    l.emission = {0.004f, 0.002f, 0.001f};
    l.method = layerMethod;
    l.lodResFactor = 0.125;
    s.fog.layers.push_back(l);
    return s;
  }

  // Length of the pixel ray inside [lo, hi] in y, from the near plane to the terrain y = 0 (or far).
  static double slabLength(const Camera& cam, const glm::dvec3& ray, double lo, double hi) {
    glm::dvec3 d = glm::normalize(ray);
    double t0 = cam.nearMetres * glm::length(ray);  // the near plane, as a distance along the ray
    double t1 = d.y < 0.0 ? cam.eye.y / -d.y : 1e30;
    if (d.y != 0.0) {
      double a = (lo - cam.eye.y) / d.y, b = (hi - cam.eye.y) / d.y;
      t0 = std::max(t0, std::min(a, b));
      t1 = std::min(t1, std::max(a, b));
    } else if (cam.eye.y < lo || cam.eye.y > hi) {
      return 0.0;
    }
    return std::max(t1 - t0, 0.0);
  }

  // with - without = layer emission x slab length (+ ground emission x length in 0..10 m).
  void expectLayerClosedForm(double eyeHeight, double pitchDeg, bool groundFog = false,
                             FogMethod layerMethod = FogMethod::Pcp) {
    SceneDesc with = layerScene(eyeHeight, pitchDeg, groundFog, layerMethod);
    SceneDesc without = with;
    without.fog.enabled = false;
    FrameStats stats;
    ImageRGBA a = test::renderGpu(*ctx, with, &stats);
    ImageRGBA b = test::renderGpu(*ctx, without);
    ASSERT_EQ(stats.fogLayerPrisms.size(), groundFog ? 2u : 1u);
    EXPECT_EQ(stats.fogLayerPrisms.back().first, "sky");
    EXPECT_GT(stats.fogLayerPrisms.back().second, 0u);
    if (groundFog) {
      EXPECT_EQ(stats.fogLayerPrisms[0].first, "ground");
      EXPECT_EQ(stats.prisms, stats.fogLayerPrisms[0].second + stats.fogLayerPrisms[1].second);
    }
    Camera cam = Camera::fromDesc(with.camera, with.image.width, with.image.height);
    double maxRel = 0.0, minLength = 1e30;
    for (int y = 0; y < a.height; ++y)
      for (int x = 0; x < a.width; ++x) {
        glm::dvec3 ray = cam.rayDirection(x + 0.5, y + 0.5);
        double layer = slabLength(cam, ray, kLayerBottom, kLayerTop);
        double ground = groundFog ? slabLength(cam, ray, 0.0, 10.0) : 0.0;
        ASSERT_GT(layer, 0.0) << "every pixel's ray crosses the layer";
        minLength = std::min(minLength, layer);
        for (int c = 0; c < 3; ++c) {
          double want = with.fog.layers[0].emission[c] * layer + (groundFog ? with.fog.emission[c] * ground : 0.0);
          double got = double(a.at(x, y)[c]) - double(b.at(x, y)[c]);
          ASSERT_TRUE(std::isfinite(got));
          maxRel = std::max(maxRel, std::abs(got - want) / want);
        }
      }
    EXPECT_LT(maxRel, 1e-3) << "eye height " << eyeHeight << ", pitch " << pitchDeg;
    std::printf("fog layer, eye %.1f m, pitch %.0f deg: max relative error %.2e (shortest path %.2f m), %llu prisms\n",
                eyeHeight, pitchDeg, maxRel, minLength, (unsigned long long)stats.prisms);
  }
};

}  // namespace

TEST_F(FogLayers, UniformLayerSeenFromBelow) { expectLayerClosedForm(10.0, 35.0); }

TEST_F(FogLayers, UniformLayerSeenFromInsideLookingDown) { expectLayerClosedForm(40.0, -35.0); }

TEST_F(FogLayers, UniformLayerSeenFromInsideLookingUp) { expectLayerClosedForm(40.0, 35.0); }

TEST_F(FogLayers, UniformLayerSeenFromAbove) { expectLayerClosedForm(80.0, -35.0); }

TEST_F(FogLayers, PrismsSeenFromInside) {
  expectLayerClosedForm(40.0, -35.0, false, FogMethod::PcpPrisms);
  expectLayerClosedForm(40.0, 35.0, false, FogMethod::PcpPrisms);
}

// The ground fog and the layer add (the terrain seen through both); the layer by the multipass method
// takes renderings of its own between the ground fog's and the colour target's.
TEST_F(FogLayers, GroundFogAndALayerAdd) {
  expectLayerClosedForm(80.0, -35.0, /*groundFog=*/true);
  expectLayerClosedForm(80.0, -35.0, /*groundFog=*/true, FogMethod::PcpMultipass);
  expectLayerClosedForm(40.0, -35.0, /*groundFog=*/true, FogMethod::PcpMultipass);
}

// Haze over the flat terrain y = 0 (no texture: its albedo), seen from 300 m up: every pixel is the
// surface radiance L0 attenuated by T = exp(-tau) plus the in-scattered S (1 - T), with tau the closed
// form of the exponential atmosphere's optical depth along the eye-to-surface segment, and the fog's
// light attenuated by the haze in front of it.
namespace {

class Haze : public Fog {
 protected:
  SceneDesc hazeScene(bool fog) {
    SceneDesc s = scene(300.0, fog);
    s.ambient = {0.2f, 0.25f, 0.3f};
    s.sun.enabled = true;
    s.sun.direction = glm::normalize(glm::vec3(0.3f, 0.8f, -0.5f));
    s.sun.color = {1.0f, 0.95f, 0.9f};
    s.sun.intensity = 3.0f;
    s.haze.enabled = true;
    s.haze.density = 40.0;
    s.haze.scaleHeightMetres = 250.0;
    s.haze.seaLevelMetres = 20.0;
    // The media's mixing is what these tests measure: the terrain lit as if nothing lay above it (the
    // volumes' shadow, with its own tests in test_volume_shadow.cpp, would put the edges of a box that
    // reaches below the terrain in the comparison: there its map is approximate).
    s.quality.shadowMap = 0;
    return s;
  }
  // Optical depth from the eye along unit d for `length` metres: the closed form, and by quadrature.
  static glm::dvec3 opticalDepth(const SceneDesc& s, const glm::dvec3& d, double length) {
    const HazeDesc& h = s.haze;
    glm::dvec3 atEye = h.density * h.rayleigh * std::exp(-(s.camera.position.y - h.seaLevelMetres) / h.scaleHeightMetres);
    double x = length * d.y / h.scaleHeightMetres;
    return atEye * (length * (std::abs(x) < 1e-8 ? 1.0 : -std::expm1(-x) / x));
  }
  static glm::dvec3 opticalDepthByQuadrature(const SceneDesc& s, const glm::dvec3& d, double length, int n = 2000) {
    const HazeDesc& h = s.haze;
    glm::dvec3 sum(0.0);
    for (int i = 0; i <= n; ++i) {  // Simpson
      double t = length * i / n, y = s.camera.position.y + t * d.y;
      double w = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
      sum += w * h.density * h.rayleigh * std::exp(-(y - h.seaLevelMetres) / h.scaleHeightMetres);
    }
    return sum * (length / n / 3.0);
  }
};

}  // namespace

TEST_F(Haze, TerrainSeenThroughAnExponentialAtmosphere) {
  SceneDesc s = hazeScene(false);
  ImageRGBA a = test::renderGpu(*ctx, s);
  Camera cam = Camera::fromDesc(s.camera, s.image.width, s.image.height);
  const glm::dvec3 albedo(s.terrain.albedo), ambient(s.ambient), sunDir(s.sun.direction);
  const glm::dvec3 sun = glm::dvec3(s.sun.color) * double(s.sun.intensity);
  const glm::dvec3 surface = albedo * (ambient + sun * std::max(sunDir.y, 0.0));  // the flat terrain's normal is +y
  double maxRel = 0.0, maxAlpha = 0.0, minT = 1.0, maxT = 0.0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      glm::dvec3 d = glm::normalize(cam.rayDirection(x + 0.5, y + 0.5));
      double length = s.camera.position.y / -d.y;
      glm::dvec3 tau = opticalDepth(s, d, length);
      if (x == a.width / 2 && y == a.height / 2) {
        glm::dvec3 q = opticalDepthByQuadrature(s, d, length);
        for (int c = 0; c < 3; ++c) ASSERT_NEAR(tau[c], q[c], 1e-10 * q[c]) << "the closed form itself";
      }
      double c2 = glm::dot(d, sunDir);
      glm::dvec3 source = 0.5 * ambient + sun * (3.0 / 16.0) * (1.0 + c2 * c2);
      double meanScattered = 0.0;
      for (int c = 0; c < 3; ++c) {
        double T = std::exp(-tau[c]);
        double want = surface[c] * T + source[c] * (1.0 - T);
        maxRel = std::max(maxRel, std::abs(double(a.at(x, y)[c]) - want) / want);
        minT = std::min(minT, T), maxT = std::max(maxT, T);
        meanScattered += (1.0 - T) / 3.0;
      }
      maxAlpha = std::max(maxAlpha, std::abs(double(a.at(x, y)[3]) - meanScattered));
    }
  EXPECT_LT(maxRel, 1e-5);  // measured 2e-7 (float)
  EXPECT_LT(maxAlpha, 1e-5);
  EXPECT_LT(minT, 0.6);  // the haze matters in this view (blue), and varies across it
  EXPECT_GT(maxT, 0.9);  // (red)
  std::printf("haze: max relative error %.2e, alpha %.2e, transmittance %.3f..%.3f\n", maxRel, maxAlpha, minT, maxT);
  // Density 0 is no haze: the image without it.
  SceneDesc off = s;
  off.haze.density = 0.0;
  SceneDesc none = s;
  none.haze.enabled = false;
  ImageRGBA b = test::renderGpu(*ctx, off), c = test::renderGpu(*ctx, none);
  EXPECT_EQ(b.pixels, c.pixels);
}

TEST_F(Haze, AttenuatesTheFogInFrontOfTheTerrain) {
 for (FogMethod method : {FogMethod::Pcp, FogMethod::PcpMultipass, FogMethod::PcpPrisms}) {  // each drawn per prism
  SceneDesc with = hazeScene(true), without = hazeScene(false);
  with.fog.method = method;
  ImageRGBA a = test::renderGpu(*ctx, with), b = test::renderGpu(*ctx, without);
  Camera cam = Camera::fromDesc(with.camera, with.image.width, with.image.height);
  double maxRel = 0.0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      glm::dvec3 d = glm::normalize(cam.rayDirection(x + 0.5, y + 0.5));
      // The fog between y = 10 and y = 0: emission x the integral of the haze's transmittance over it.
      double t0 = (with.camera.position.y - 10.0) / -d.y, t1 = with.camera.position.y / -d.y;
      glm::dvec3 want(0.0);
      const int n = 400;
      for (int i = 0; i <= n; ++i) {
        double t = t0 + (t1 - t0) * i / n, w = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
        glm::dvec3 tau = opticalDepth(with, d, t);
        want += w * glm::dvec3(std::exp(-tau.x), std::exp(-tau.y), std::exp(-tau.z));
      }
      want *= (t1 - t0) / n / 3.0 * glm::dvec3(with.fog.emission);
      for (int c = 0; c < 3; ++c) {
        double got = double(a.at(x, y)[c]) - double(b.at(x, y)[c]);
        maxRel = std::max(maxRel, std::abs(got - want[c]) / want[c]);
      }
    }
  // The fog takes the haze's transmittance at its segment's midpoint: exact to second order in the
  // change of the optical depth across the 10 m layer (measured 4e-5).
  EXPECT_LT(maxRel, 3e-4) << enumName(method);
  std::printf("fog through haze, %s: max relative error %.2e\n", std::string(enumName(method)).c_str(), maxRel);
 }
}

// A uniform box volume between the eye and the hazy terrain (the scene above): the haze attenuates and
// in-scatters in front of the volume, inside it and behind it, as one medium with the volume's emission
// and extinction. Expected per pixel: the summed medium integrated along the ray, front to back: the
// haze alone up to the box (closed form), haze + volume inside it (Simpson, 2000 steps: the integrand
// is smooth), haze alone to the terrain, then the surface. Every primitive, method exact. Tolerance:
// the exact method's 1e-3 (the volume's own quadrature; the haze taken per cell at its middle varies by
// beta x the cell's 20 m, ~2e-2 x 1e-3 of optical depth, far less).
TEST_F(Haze, IsOneMediumWithAVolumeInFrontOfTheTerrain) {
  SceneDesc s = hazeScene(false);
  const glm::dvec3 lo(-60.0, 60.0, -360.0);
  const glm::ivec3 n(7, 6, 7);
  const double voxel = 20.0;
  const glm::dvec3 hi = lo + glm::dvec3(n - 1) * voxel;
  const glm::vec3 e(0.004f, 0.003f, 0.002f);
  const float rho = 0.01f;
  std::vector<LatticeMesh> meshes{test::boxMesh(n, voxel, [](int, int, int) { return 1.0f; }, lo)};
  s.volumes.push_back(uniformBox(e, rho));

  Camera cam = Camera::fromDesc(s.camera, s.image.width, s.image.height);
  const glm::dvec3 albedo(s.terrain.albedo), ambient(s.ambient), sunDir(s.sun.direction);
  const glm::dvec3 sun = glm::dvec3(s.sun.color) * double(s.sun.intensity);
  const glm::dvec3 surface = albedo * (ambient + sun * std::max(sunDir.y, 0.0));
  const HazeDesc& h = s.haze;
  const glm::dvec3 atEye = h.density * h.rayleigh * std::exp(-(s.camera.position.y - h.seaLevelMetres) / h.scaleHeightMetres);
  ImageRGBA want{s.image.width, s.image.height, std::vector<float>(size_t(s.image.width) * s.image.height * 4, 0.0f)};
  int throughBox = 0;
  for (int y = 0; y < want.height; ++y)
    for (int x = 0; x < want.width; ++x) {
      const glm::dvec3 d = glm::normalize(cam.rayDirection(x + 0.5, y + 0.5));
      const glm::dvec3 eye = s.camera.position;
      double ta = 0.0, tb = 1e30;  // the ray in the box (slabs)
      for (int a = 0; a < 3; ++a) {
        double u = (lo[a] - eye[a]) / d[a], w = (hi[a] - eye[a]) / d[a];
        ta = std::max(ta, std::min(u, w));
        tb = std::min(tb, std::max(u, w));
      }
      const double tg = eye.y / -d.y;
      if (!(tb > ta)) ta = tb = tg;  // no box: haze to the ground
      throughBox += ta < tb;
      const double c2 = glm::dot(d, sunDir);
      const glm::dvec3 source = 0.5 * ambient + sun * (3.0 / 16.0) * (1.0 + c2 * c2);
      auto hazeTau = [&](double t0, double t1) {  // the closed form over [t0, t1]
        auto from0 = [&](double t) {
          double xx = t * d.y / h.scaleHeightMetres;
          return atEye * (t * (std::abs(xx) < 1e-8 ? 1.0 : -std::expm1(-xx) / xx));
        };
        return from0(t1) - from0(t0);
      };
      glm::dvec3 L(0.0), tau(0.0);
      auto hazeOnly = [&](double t0, double t1) {
        glm::dvec3 dt = hazeTau(t0, t1);
        for (int c = 0; c < 3; ++c) L[c] += std::exp(-tau[c]) * source[c] * -std::expm1(-dt[c]);
        tau += dt;
      };
      hazeOnly(0.0, ta);
      if (tb > ta) {  // Simpson over the box: E = beta S + e, K = beta + rho
        const int steps = 2000;
        const double hstep = (tb - ta) / steps;
        auto beta = [&](double t) { return atEye * std::exp(-t * d.y / h.scaleHeightMetres); };
        glm::dvec3 inner(0.0);
        auto integrand = [&](double t) {
          glm::dvec3 tt = tau + hazeTau(ta, t) + double(rho) * (t - ta);
          glm::dvec3 E = beta(t) * source + glm::dvec3(e);
          return glm::dvec3(E.x * std::exp(-tt.x), E.y * std::exp(-tt.y), E.z * std::exp(-tt.z));
        };
        for (int i = 0; i <= steps; ++i) {
          double w = (i == 0 || i == steps) ? 1.0 : (i % 2 ? 4.0 : 2.0);
          inner += w * integrand(ta + i * hstep);
        }
        L += inner * (hstep / 3.0);
        tau += hazeTau(ta, tb) + double(rho) * (tb - ta);
      }
      hazeOnly(tb, tg);
      for (int c = 0; c < 3; ++c) want.at(x, y)[c] = float(L[c] + std::exp(-tau[c]) * surface[c]);
    }
  ASSERT_GT(throughBox, 200);  // the box covers a good part of the view
  for (VolumePrimitive p : {VolumePrimitive::Bricks, VolumePrimitive::Cells, VolumePrimitive::Tets}) {
    SceneDesc sp = s;
    sp.quality.primitive = p;
    ImageRGBA got = test::renderGpu(*ctx, sp, nullptr, meshes);
    const double maxRel = maxRelativeError(got, want);
    EXPECT_LT(maxRel, 1e-3) << enumName(p);
    if (maxRel > 1e-3) test::writeDiff("haze-volume", got, want);
    std::printf("haze and a volume, %s: max relative error %.2e\n", std::string(enumName(p)).c_str(), maxRel);
  }
}

// A uniform box volume inside a uniform fog layer (the 10 m layer over flat terrain above, emission e_f,
// no extinction), seen from above and from inside the fog: one medium along each ray, with the fog in
// front of the box unattenuated by it, inside it mixed with it and behind it attenuated by it:
//     L = e_f l_front + (e_f + e_v) / rho (1 - exp(-rho l)) + exp(-rho l) (e_f l_back + L_surface)
// (l_front, l, l_back the path lengths before, in and after the box). The volume pieces give back the
// fog in front of them that their opacity hides, F(t) alpha, with F from the fog's slices in front of
// and inside the box's depth range (glsl/media_box.glsl: exact here, the fog being uniform along the
// ray inside the box) and taken at each cell's middle (second order in its optical depth).
TEST_F(Fog, AVolumeInsideTheFogIsOneMediumWithIt) {
  for (double eyeHeight : {300.0, 9.0}) {
    SceneDesc with = scene(eyeHeight, true), without = scene(eyeHeight, false);
    const Camera cam = Camera::fromDesc(with.camera, with.image.width, with.image.height);
    // The box: 120 x 6 x 100 m, from 2 to 8 m up, where the central ray meets the fog.
    const double zc = -eyeHeight / std::tan(35.0 * M_PI / 180.0);
    const glm::dvec3 lo(-60.0, 2.0, zc - (eyeHeight > 100.0 ? 50.0 : 5.0)), size(120.0, 6.0, 99.0);
    // Cells of 3 m from 300 m (a third of a pixel: smaller ones meet the fans' known coverage defect on
    // grazing rays, docs/architecture.md), of 1 m from inside the fog.
    const double voxel = eyeHeight > 100.0 ? 3.0 : 1.0;
    const glm::ivec3 n = glm::ivec3(size / voxel) + 1;
    const glm::dvec3 hi = lo + glm::dvec3(n - 1) * voxel;
    const glm::vec3 ev(0.02f, 0.01f, 0.005f);
    const float rho = 0.15f;
    std::vector<LatticeMesh> meshes{test::boxMesh(n, voxel, [](int, int, int) { return 1.0f; }, lo)};
    with.volumes.push_back(uniformBox(ev, rho));
    const ImageRGBA surface = test::renderGpu(*ctx, without);
    const glm::dvec3 ef(with.fog.emission);
    ImageRGBA want = surface;
    int inBox = 0;
    for (int y = 0; y < want.height; ++y)
      for (int x = 0; x < want.width; ++x) {
        const glm::dvec3 d = glm::normalize(cam.rayDirection(x + 0.5, y + 0.5));  // t in metres
        const glm::dvec3 e = with.camera.position;
        // The fog from its top or from the near plane (planar `near`, in metres along d) to the ground.
        const double nearAlong = with.camera.nearMetres / glm::dot(d, glm::dvec3(cam.forward));
        const double tg = e.y / -d.y, tf = std::max((e.y - 10.0) / -d.y, nearAlong);
        double ta = 0.0, tb = 1e30;
        for (int a = 0; a < 3; ++a) {
          double u = (lo[a] - e[a]) / d[a], w = (hi[a] - e[a]) / d[a];
          ta = std::max(ta, std::min(u, w));
          tb = std::min(tb, std::max(u, w));
        }
        glm::dvec3 L;
        double T = 1.0;
        if (tb > ta) {
          ++inBox;
          const double l = tb - ta;
          T = std::exp(-rho * l);
          L = ef * (ta - tf) + (ef + glm::dvec3(ev)) * (-std::expm1(-rho * l) / rho) + T * ef * (tg - tb);
        } else {
          L = ef * (tg - tf);
        }
        for (int c = 0; c < 3; ++c) want.at(x, y)[c] = float(L[c] + T * surface.at(x, y)[c]);
      }
    ASSERT_GT(inBox, 100) << eyeHeight;
    for (VolumePrimitive p : {VolumePrimitive::Bricks, VolumePrimitive::Cells, VolumePrimitive::Tets}) {
      SceneDesc sp = with;
      sp.quality.primitive = p;
      FrameStats stats;
      ImageRGBA got = test::renderGpu(*ctx, sp, &stats, meshes);
      const double maxRel = maxRelativeError(got, want);
      // The exact method's budget (tests/gpu/volume_scenes.h) in linear radiance (values 0.15-0.5), but
      // for the fans' known defect on grazing rays (docs/architecture.md: a few pixels of tets and cells
      // in general position up to ~1e-2 relative; the same pixels without the fog, measured 4e-3).
      const test::PixelBudget budget = test::pixelBudget(VolumeMethod::Exact);
      const ImageDiff e = compareImages(got, want, budget.maxAbs);
      EXPECT_LE(e.pixelsOver, p == VolumePrimitive::Bricks ? 0u : 4u) << enumName(p) << ", eye " << eyeHeight;
      EXPECT_LT(maxRel, 1e-2) << enumName(p) << ", eye " << eyeHeight;
      EXPECT_LT(e.rms, budget.rms) << enumName(p) << ", eye " << eyeHeight;
      if (HasFailure()) test::writeDiff("fog-volume-" + std::string(enumName(p)), got, want);
      std::printf("a volume in fog, eye %.0f m, %s: max %.2e (%zu pixels over %.0e), rms %.2e, max relative %.2e\n",
                  eyeHeight, std::string(enumName(p)).c_str(), e.maxAbs, e.pixelsOver, budget.maxAbs, e.rms, maxRel);
    }
  }
}

// Every pair and the triple of haze, PCP fog and a volume over the flat terrain, from above, from
// inside the fog and from inside the fog and the volume (the near plane cutting it), every primitive,
// against the CPU reference of the one medium (nebel reference: the frame's LOD mesh, its prisms, the
// haze and the volume summed along each ray, in double). The box's outer cells ramp to 0 across the
// fog's top, so a piece's extinction varies along it where the fog is in it (fogWeight takes it linear
// along the piece), and from inside the fog the haze dims it by ~10% along the box (the middle slice
// holds the fog unhazed, and the haze is applied across its span: fogMidBefore). Budget: the exact
// method's 1e-3 (max and RMS in linear radiance), but for the fans' known defect on grazing rays at a few
// pixels of cells and tets from 300 m (docs/architecture.md: the volume alone, the first case, shows it
// at 2 and 18 pixels up to 1.7e-3, and the mixed cases at the same counts); bricks, and every primitive
// from inside the fog, measured within 4e-5. Before step 11: max 0.2; before the
// fog's ramp and haze were modelled across a piece and the span, 2.3e-3 and 1.8e-3 (bricks).
TEST_F(Haze, HazeFogAndAVolumeAgainstTheReference) {
  struct Case {
    const char* name;
    bool haze, fog;
    double eyeHeight;
    bool eyeInVolume;  // the volume around the eye (the near plane cuts it), in the fog
  };
  const Case cases[] = {{"volume alone", false, false, 300.0, false},
                        {"haze+volume", true, false, 300.0, false},
                        {"fog+volume", false, true, 300.0, false},
                        {"haze+fog+volume", true, true, 300.0, false},
                        {"haze+fog+volume, inside the fog", true, true, 9.0, false},
                        {"haze+fog+volume, inside both", true, true, 5.0, true}};
  for (const Case& c : cases) {
    SceneDesc s = hazeScene(c.fog);
    s.camera.position.y = c.eyeHeight;
    s.camera.lookAt = {0.0, c.eyeHeight - std::tan(35.0 * M_PI / 180.0), -1.0};
    s.haze.enabled = c.haze;
    const double zc = -c.eyeHeight / std::tan(35.0 * M_PI / 180.0);
    const double voxel = c.eyeHeight > 100.0 ? 3.0 : 1.0;
    const glm::dvec3 lo(-60.0, 2.0, c.eyeInVolume ? -90.0 : zc - (c.eyeHeight > 100.0 ? 50.0 : 5.0));
    const glm::ivec3 n = glm::ivec3(glm::dvec3(120.0, 6.0, 99.0) / voxel) + 1;
    std::vector<LatticeMesh> meshes{test::boxMesh(n, voxel, [](int, int, int) { return 1.0f; }, lo)};
    VolumeDesc v;
    v.file = "in-memory";
    v.emission = test::rampEmission({0.02f, 0.01f, 0.005f});
    v.absorption = test::rampAbsorption(0.15f);
    v.method = VolumeMethod::Exact;
    s.volumes.push_back(v);
    const ImageRGBA ref = renderReference(s, meshes, nullptr, ReferenceTerrainLod::Frame);
    for (VolumePrimitive p : {VolumePrimitive::Bricks, VolumePrimitive::Cells, VolumePrimitive::Tets}) {
      SceneDesc sp = s;
      sp.quality.primitive = p;
      ImageRGBA got = test::renderGpu(*ctx, sp, nullptr, meshes);
      const test::PixelBudget budget = test::pixelBudget(VolumeMethod::Exact);
      const ImageDiff e = compareImages(got, ref, budget.maxAbs);
      const std::string label = std::string(c.name) + ", " + std::string(enumName(p));
      // The fans' defect: the volume alone shows it at the same counts (cells 2, tets 18 pixels over).
      EXPECT_LE(e.pixelsOver, p == VolumePrimitive::Bricks ? 0u : (p == VolumePrimitive::Cells ? 4u : 24u)) << label;
      EXPECT_LT(e.maxAbs, 2.0 / 255.0) << label;
      EXPECT_LT(e.rms, budget.rms) << label;
      if (HasFailure()) test::writeDiff("haze-fog-volume", got, ref);
      std::printf("%-34s %-7s max %.2e (%zu pixels over %.0e), rms %.2e\n", c.name, std::string(enumName(p)).c_str(),
                  e.maxAbs, e.pixelsOver, budget.maxAbs, e.rms);
    }
    // The bricks' sampled march (quality.brick_step) mixes each piece alike (mixedPiece): a quarter cell
    // within the default quality's budget (its misses are the box's outer cells, ramping to 0).
    SceneDesc sm = s;
    sm.quality.brickStep = 0.25;
    const ImageDiff e = compareImages(test::renderGpu(*ctx, sm, nullptr, meshes), ref, 2.0 / 255.0);
    std::printf("%-34s march   max %.2e (%zu pixels over 2/255), rms %.2e\n", c.name, e.maxAbs, e.pixelsOver, e.rms);
    EXPECT_LE(e.maxAbs, 2.0 / 255.0) << c.name << ", brick_step 0.25";
    EXPECT_LE(e.rms, 1e-3) << c.name << ", brick_step 0.25";
  }
}

// The Yukon demo (64 x 64, ground fog and sky layer, the eye inside the sky layer, fog behind hills):
// the three exact pcp forms agree. They compute the same path lengths with different float sums (pcp:
// its boundary crossings; pcp_prisms: each prism's entry and exit; pcp_multipass: every face), each
// term rounded to ~1e-7 relative of depths up to ~1 km, so 1/255 (one display step) is far more than
// enough; the measured difference is printed.
TEST_F(Fog, YukonPcpFormsAgree) {
  const fs::path file = fs::path(NEBEL_SOURCE_DIR) / "scenes" / "yukon.json";
  if (!fs::exists(fs::path(NEBEL_SHARED_DATA) / "yukon" / "Yukon.map.pgm")) GTEST_SKIP() << "../shared/data is absent";
  auto render = [&](const std::string& method) {
    SceneDesc s = loadScene(file, {"image.width=64", "image.height=64", "fog.method=\"" + method + "\"",
                                   "fog.layers.0.method=\"" + method + "\""});
    FrameStats stats;
    ImageRGBA img = test::renderGpu(*ctx, s, &stats);
    EXPECT_GT(stats.prisms, 3000u) << method;
    return img;
  };
  // Preintegrated at the scene's absorption 0 (the prisms as tets through the volume engine) too.
  const ImageRGBA pcp = render("pcp");
  double fog = 0.0;
  for (size_t i = 0; i < pcp.pixels.size(); i += 4) fog = std::max(fog, double(pcp.pixels[i + 2]));
  EXPECT_GT(fog, 0.1) << "fog in view";
  for (const char* method : {"pcp_prisms", "pcp_multipass", "preintegrated"}) {
    const ImageRGBA other = render(method);
    test::ImageDiff d = test::compareImages(pcp, other, 1.0 / 255.0);
    if (d.maxAbs > 1.0 / 255.0) test::writeDiff(std::string("yukon-pcp-") + method, pcp, other);
    EXPECT_LE(d.maxAbs, 1.0 / 255.0) << method;
    EXPECT_EQ(d.nonFinite, 0u);
    std::printf("yukon: pcp against %s: max |difference| %.2e, rms %.2e\n", method, d.maxAbs, d.rms);
  }
}

// Two box volumes whose extents overlap in depth and on screen (a cloud inside another's bounds),
// over the flat terrain, from above and with the eye inside both (the near plane cutting them),
// against the CPU reference of their summed media: with different sources (emission / extinction), so
// that compositing one whole over the other is wrong where they overlap (as before step 11: measured
// with overlap_slices 1, which still cuts off the parts where only one lies). Every primitive, method
// exact; the default 32 slices within the default quality's budget (max 2/255, RMS 1e-3), 64 within
// the exact method's (max and RMS 1e-3 in linear radiance: tests/gpu/volume_scenes.h; but tets show
// 1.1e-3 at one pixel from above, the same with 32 slices: the fans' defect). The error falls as
// 1 / slices^2 (renderer.cpp overlappingMedia): from above, max 0.57 with 1 slice, 2.1e-3 to 2.5e-3
// with 16, 5.4e-4 to 1.1e-3 with 32, 2.6e-4 (bricks) with 64; inside both 0.13, 6.4e-4, 1.5e-4.
TEST_F(Fog, OverlappingVolumesInterleave) {
  for (bool inside : {false, true}) {
    SceneDesc s = scene(300.0, false);
    const double zc = -300.0 / std::tan(35.0 * M_PI / 180.0);
    if (inside) {  // the eye inside both boxes, the near plane cutting them
      s.camera.position = {0.0, 20.0, zc + 10.0};
      s.camera.lookAt = {0.0, 20.0 - std::tan(35.0 * M_PI / 180.0), zc + 9.0};
    }
    const double voxel = 3.0;
    const glm::ivec3 n(41, 11, 34);
    const glm::dvec3 loA(-60.0, 2.0, zc - 50.0), loB(-30.0, 14.0, zc - 20.0);
    std::vector<LatticeMesh> meshes{test::boxMesh(n, voxel, [](int, int, int) { return 1.0f; }, loA),
                                    test::boxMesh(n, voxel, [](int, int, int) { return 1.0f; }, loB)};
    s.volumes.push_back(uniformBox({0.02f, 0.01f, 0.005f}, 0.02f));
    s.volumes.push_back(uniformBox({0.001f, 0.004f, 0.02f}, 0.06f));
    const ImageRGBA ref = renderReference(s, meshes, nullptr, ReferenceTerrainLod::Frame);
    for (VolumePrimitive p : {VolumePrimitive::Bricks, VolumePrimitive::Cells, VolumePrimitive::Tets})
      for (int slices : {1, 32, 64}) {
        SceneDesc sp = s;
        sp.quality.primitive = p;
        sp.quality.overlapSlices = slices;
        ImageRGBA got = test::renderGpu(*ctx, sp, nullptr, meshes);
        const double maxRel = maxRelativeError(got, ref);
        const ImageDiff e = compareImages(got, ref, 2.0 / 255.0);
        const std::string label =
            std::string(enumName(p)) + ", " + std::to_string(slices) + " slices" + (inside ? ", eye inside both" : "");
        if (slices == 1) EXPECT_GT(e.maxAbs, 2.0 / 255.0) << label;  // the test sees the overlap
        if (slices == 32) {
          EXPECT_LT(e.maxAbs, 2.0 / 255.0) << label;
          EXPECT_LT(e.rms, 1e-3) << label;
        }
        const test::PixelBudget exact = test::pixelBudget(VolumeMethod::Exact);
        if (slices == 64) {  // but for the fans' known defect on grazing rays (a few pixels: see above)
          EXPECT_LE(compareImages(got, ref, exact.maxAbs).pixelsOver, p == VolumePrimitive::Bricks ? 0u : 4u) << label;
          EXPECT_LT(e.rms, exact.rms) << label;
        }
        if (HasFailure()) test::writeDiff("overlapping-volumes", got, ref);
        std::printf("overlapping volumes, %-6s %2d slices%s: max %.2e, rms %.2e, max relative %.2e\n",
                    std::string(enumName(p)).c_str(), slices, inside ? ", eye inside both" : "", e.maxAbs, e.rms, maxRel);
      }
  }
}

// A `preintegrated` fog layer (10 m, emission and absorption) with a box volume above it (their boxes
// apart: a plane between them orders them exactly, Renderer::volumePasses) and one whose base dips
// into it (their boxes intersect: drawn interleaved in depth slices), from above and from inside the
// fog, every primitive, against the CPU reference of the summed medium. Where they intersect the
// error falls as 1 / slices^2 but is larger than between two volumes that fill the same slices: inside
// a slice the cloud lies partly in front of the fog (above it), so one of the two orders is wrong
// there (measured from 300 m: max 4.3e-2 with 1 slice, 1.4e-2 with 16, 2.6e-3 to 3.4e-3 with the default
// 32, 6.2e-4 to 1.5e-3 with 64). Budget: the default quality's max 2/255 and RMS 1e-3 (with intersecting
// boxes from the default 32 slices up).
TEST_F(Fog, PreintegratedFogAndAVolumeAreOneMedium) {
  for (double eyeHeight : {300.0, 6.0})
    for (double base : {14.0, 4.0}) {
      SceneDesc s = scene(eyeHeight, true, FogMethod::Preintegrated);
      s.fog.absorption = 0.05f;
      const double zc = -eyeHeight / std::tan(35.0 * M_PI / 180.0);
      const double voxel = eyeHeight > 100.0 ? 3.0 : 1.0;
      const glm::dvec3 lo(-60.0, base, zc - (eyeHeight > 100.0 ? 50.0 : 5.0));
      const glm::ivec3 n = glm::ivec3(glm::dvec3(120.0, 12.0, 99.0) / voxel) + 1;
      std::vector<LatticeMesh> meshes{test::boxMesh(n, voxel, [](int, int, int) { return 1.0f; }, lo)};
      s.volumes.push_back(uniformBox({0.02f, 0.01f, 0.005f}, 0.1f));
      const ImageRGBA ref = renderReference(s, meshes, nullptr, ReferenceTerrainLod::Frame);
      const bool intersect = base < 10.0;
      for (VolumePrimitive p : {VolumePrimitive::Bricks, VolumePrimitive::Cells, VolumePrimitive::Tets})
        for (int slices : intersect ? std::vector<int>{1, 16, 32, 64} : std::vector<int>{32}) {
          SceneDesc sp = s;
          sp.quality.primitive = p;
          sp.quality.overlapSlices = slices;
          FrameStats stats;
          ImageRGBA got = test::renderGpu(*ctx, sp, &stats, meshes);
          const ImageDiff e = compareImages(got, ref, 2.0 / 255.0);
          const std::string label = fmt::format("eye {} m, base {} m, {}, {} slices", eyeHeight, base, enumName(p), slices);
          EXPECT_EQ(stats.interleavedVolumes, intersect ? 2u : 0u) << label;
          if (slices >= 32) {  // the default and more
            EXPECT_LT(e.maxAbs, 2.0 / 255.0) << label;
            EXPECT_LT(e.rms, 1e-3) << label;
          }
          if (HasFailure()) test::writeDiff("preintegrated-fog-volume", got, ref);
          std::printf("preintegrated fog and a volume, %s: max %.2e, rms %.2e\n", label.c_str(), e.maxAbs, e.rms);
        }
    }
}

// Fog below a cloud (the ground fog, 0-10 m) and a layer above it (35-45 m), every fog method (both in
// the same one; `preintegrated` with absorption), a box volume between them (12-30 m), seen from above
// all of them and from beside the cloud looking up at the layer, every primitive, against the CPU
// reference of the summed medium: the fog in front of the cloud unattenuated by it, behind it
// attenuated. Budget: the default quality's max 2/255, RMS 1e-3 (measured: bricks 5.6e-6, cells and
// tets 8.6e-4 at most: within the exact method's 1e-3 too; the fog and the cloud are apart here, each
// ordered exactly). The third view: a tall cloud (4-46 m) through both layers, the same budget
// (measured: PCP methods 5.1e-6 bricks, 6.4e-4 tets; preintegrated 1.4e-3). The PCP fog inside the
// volumes' depth range is then two intervals on a ray, which fall in different parts of the fog slices
// (media_box.glsl: one span each; with one span for the whole range it was 3.3e-2, rms 3.1e-3), and the
// preintegrated layers each intersect the cloud: the three are sliced over the cloud's depth only, the
// layers apart kept in their exact order inside every slice (slicing the terrain-wide common depth of
// the two layers, as before, gave 5.2e-2).
TEST_F(FogLayers, FogBelowAndAboveACloudEveryMethod) {
  struct View {
    double eyeHeight, pitchDeg, zNear, zFar, bottom = 14.0, height = 14.0;
  };
  for (const View& v : {View{300.0, -35.0, -450.0, -350.0}, View{20.0, 20.0, -80.0, -40.0},
                        View{300.0, -35.0, -450.0, -350.0, 4.0, 42.0}})
    for (FogMethod m : {FogMethod::Pcp, FogMethod::PcpPrisms, FogMethod::PcpMultipass, FogMethod::Preintegrated}) {
      SceneDesc s = layerScene(v.eyeHeight, v.pitchDeg, true, m);
      s.fog.method = m;
      if (m == FogMethod::Preintegrated) s.fog.absorption = s.fog.layers[0].absorption = 0.02f;
      // Cells of 3 m from 300 m, as in Fog.AVolumeInsideTheFogIsOneMediumWithIt (smaller ones meet the
      // fans' known coverage defect on grazing rays: 2 m cells showed one pixel at 7.9e-3 with tets).
      const double voxel = v.eyeHeight > 100.0 ? 3.0 : 2.0;
      const glm::dvec3 lo(-60.0, v.bottom, v.zNear);
      const glm::ivec3 n = glm::ivec3(glm::dvec3(120.0, v.height, v.zFar - v.zNear) / voxel) + 1;
      std::vector<LatticeMesh> meshes{test::boxMesh(n, voxel, [](int, int, int) { return 1.0f; }, lo)};
      s.volumes.push_back(uniformBox({0.02f, 0.01f, 0.005f}, 0.05f));
      const ImageRGBA ref = renderReference(s, meshes, nullptr, ReferenceTerrainLod::Frame);
      for (VolumePrimitive p : {VolumePrimitive::Bricks, VolumePrimitive::Cells, VolumePrimitive::Tets}) {
        SceneDesc sp = s;
        sp.quality.primitive = p;
        ImageRGBA got = test::renderGpu(*ctx, sp, nullptr, meshes);
        const ImageDiff e = compareImages(got, ref, 2.0 / 255.0);
        const std::string label = fmt::format("eye {} m, cloud {}-{} m, {}, {}", v.eyeHeight, v.bottom,
                                              v.bottom + v.height, enumName(m), enumName(p));
        EXPECT_LT(e.maxAbs, 2.0 / 255.0) << label;
        EXPECT_LT(e.rms, 1e-3) << label;
        // The tall cloud's bricks through the PCP fog: each layer one span of its own part, exact to
        // float (measured 5.1e-6; 7e-5 when a part without fog stretched the span next to it).
        if (v.height > 20.0 && p == VolumePrimitive::Bricks && m != FogMethod::Preintegrated)
          EXPECT_LT(e.maxAbs, 2e-5) << label;
        if (HasFailure()) test::writeDiff("fog-around-a-cloud", got, ref);
        std::printf("fog below and above a cloud, %s: max %.2e, rms %.2e\n", label.c_str(), e.maxAbs, e.rms);
      }
    }
}

// A `pcp` layer and a `preintegrated` one, each above the other, no volume, seen from above both and
// from between them, against the CPU reference: the preintegrated fog gives back the PCP fog in front of
// it (the media box holds its box), so the PCP layer in front is not attenuated by it (before step 11
// it was, by the preintegrated fog's whole transmittance, ~exp(-0.08 x 17 m) = 0.26 from above).
// Budget: the default quality's max 2/255, RMS 1e-3 (measured 3.4e-6: both are uniform along the ray).
TEST_F(FogLayers, PcpFogInFrontOfPreintegratedFogIsNotAttenuatedByIt) {
  for (double eyeHeight : {80.0, 20.0})
    for (bool preintegratedBelow : {true, false}) {
      SceneDesc s = layerScene(eyeHeight, eyeHeight > 50.0 ? -35.0 : 30.0, true,
                               preintegratedBelow ? FogMethod::Pcp : FogMethod::Preintegrated);
      s.fog.method = preintegratedBelow ? FogMethod::Preintegrated : FogMethod::Pcp;
      s.fog.absorption = s.fog.layers[0].absorption = 0.08f;
      const ImageRGBA ref = renderReference(s, {}, nullptr, ReferenceTerrainLod::Frame);
      FrameStats stats;
      ImageRGBA got = test::renderGpu(*ctx, s, &stats);
      const ImageDiff e = compareImages(got, ref, 2.0 / 255.0);
      const std::string label = fmt::format("eye {} m, preintegrated {}", eyeHeight, preintegratedBelow ? "below" : "above");
      EXPECT_LT(e.maxAbs, 2.0 / 255.0) << label;
      EXPECT_LT(e.rms, 1e-3) << label;
      if (HasFailure()) test::writeDiff("pcp-and-preintegrated-fog", got, ref);
      std::printf("pcp and preintegrated fog, %s: max %.2e, rms %.2e\n", label.c_str(), e.maxAbs, e.rms);
    }
}
