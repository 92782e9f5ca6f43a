// nebel from Python (pybind11): scenes from files or dicts with the scene reader's validation, volumes
// from numpy arrays, a Renderer reused across calls (the GIL released while it renders), the CPU
// reference and the bench sweep. docs/python.md has the API and a worked example.
#include "app/commands.h"
#include "core/camera.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/scene.h"
#include "core/version.h"
#include "optics/reference.h"
#include "render/renderer.h"
#include "terrain/geotiff.h"
#include "terrain/terrain_data.h"
#include "vk/context.h"
#include "volume/lattice_mesh.h"
#include "volume/procedural_volume.h"
#include "volume/vdb_volume.h"

#include <glm/gtc/matrix_transform.hpp>
#include <nlohmann/json.hpp>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <fstream>
#include <mutex>
#include <regex>

namespace py = pybind11;
using namespace nebel;

namespace {

PyObject* gError = nullptr;       // nebel.Error: anything nebel refuses or fails at
PyObject* gSceneError = nullptr;  // nebel.SceneError(Error): a scene's reader, with file, line, column, key

// A scene reader's message, "FILE:LINE:COLUMN: KEY: problem" (or "--set ...: KEY: problem", or a file
// and a problem), as a nebel.SceneError with those attributes (None where the message has none).
[[noreturn]] void raiseSceneError(const std::string& message) {
  py::object file = py::none(), line = py::none(), column = py::none(), key = py::none();
  std::smatch m;
  static const std::regex located(R"(^(.*?):(\d+):(\d+): (.*)$)");
  // The first "KEY: " after the location (or after a --set label, which ends in ": ").
  static const std::regex keyed(R"((?:^|: )([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z0-9_]+)*): )");
  std::string rest = message;
  if (std::regex_match(message, m, located)) {
    file = py::str(m[1].str());
    line = py::int_(std::stoi(m[2].str()));
    column = py::int_(std::stoi(m[3].str()));
    rest = m[4].str();
  }
  std::smatch k;
  if (std::regex_search(rest, k, keyed)) key = py::str(k[1].str());
  py::object type = py::reinterpret_borrow<py::object>(gSceneError);
  py::object error = type(message);
  error.attr("file") = file;
  error.attr("line") = line;
  error.attr("column") = column;
  error.attr("key") = key;
  PyErr_SetObject(gSceneError, error.ptr());
  throw py::error_already_set();
}

// Runs f, turning the reader's UserError into SceneError.
template <typename F>
auto readingScene(F&& f) {
  try {
    return f();
  } catch (const UserError& e) {
    raiseSceneError(e.what());
  }
}

std::string jsonText(const py::handle& value) {
  try {
    return py::module_::import("json").attr("dumps")(value, py::arg("allow_nan") = false).cast<std::string>();
  } catch (py::error_already_set& e) {
    throw py::value_error(std::string("not representable as JSON: ") + e.what());
  }
}

// A volume's voxels (in memory) or a file and grid.
struct PyVolume {
  std::shared_ptr<const ArrayVolume> array;
  std::string file, grid;
};

// A scene: the JSON as written (or built), the --set style edits on it and the in-memory volumes it
// names; the SceneDesc is read again through the scene reader after every change.
struct PyScene {
  nlohmann::json root;
  std::string name;
  std::filesystem::path baseDir;
  bool fromFile = false;
  std::vector<std::string> overrides;
  ArrayVolumes arrays;
  SceneDesc desc;

  SceneDesc read(const std::vector<std::string>& extra = {}) const {
    std::vector<std::string> all = overrides;
    all.insert(all.end(), extra.begin(), extra.end());
    SceneDesc d = parseScene(root.dump(), name, baseDir, all, &arrays);
    if (fromFile) d.file = name;
    resolveTerrainGeoreference(d);
    resolveFov(d.camera, d.image.width, d.image.height);
    return d;
  }
  void rebuild() { desc = readingScene([&] { return read(); }); }
};

PyScene loadPyScene(const std::string& path) {
  PyScene s;
  readingScene([&] { return nebel::loadScene(path); });  // the file checks, and its errors with file:line:column
  std::ifstream in(path, std::ios::binary);
  s.root = nlohmann::json::parse(in);
  s.name = path;
  s.fromFile = true;
  const std::filesystem::path p(path);
  s.baseDir = std::filesystem::absolute(p.has_parent_path() ? p.parent_path() : std::filesystem::path("."));
  s.rebuild();
  return s;
}

PyScene sceneFromDict(const py::dict& d, const py::object& baseDir) {
  PyScene s;
  s.name = "<dict>";
  const std::string text = jsonText(d);
  s.root = readingScene([&] { return nlohmann::json::parse(text); });
  s.baseDir = baseDir.is_none() ? std::filesystem::current_path() : std::filesystem::path(baseDir.cast<std::string>());
  s.rebuild();
  return s;
}

void sceneSet(PyScene& s, const std::string& key, const py::object& value) {
  s.overrides.push_back(key + "=" + jsonText(value));
  try {
    s.rebuild();
  } catch (...) {
    s.overrides.pop_back();
    throw;
  }
}

void sceneAddVolume(PyScene& s, const PyVolume& v, const py::kwargs& keys) {
  nlohmann::json entry = nlohmann::json::parse(jsonText(keys));
  if (v.array) {
    const std::string name = "array" + std::to_string(s.arrays.size());
    s.arrays[name] = v.array;
    entry["array"] = name;
  } else {
    entry["file"] = v.file;
    entry["grid"] = v.grid;
  }
  if (!s.root.contains("volumes")) s.root["volumes"] = nlohmann::json::array();
  if (!s.root["volumes"].is_array()) raiseSceneError("volumes: must be an array of volume objects");
  s.root["volumes"].push_back(entry);
  try {
    s.rebuild();
  } catch (...) {
    s.root["volumes"].erase(s.root["volumes"].size() - 1);
    throw;
  }
}

// density: a float32/float64 3-D array; axes "zyx" (numpy's C order of most simulation codes: the
// last index is x) or "xyz". NaN and infinities are errors; negative values read as 0 (the loaders'
// policy).
PyVolume volumeFromNumpy(const py::object& input, const py::object& voxelSize, const py::object& origin,
                         const std::string& axes) {
  if (!py::isinstance<py::array>(input))
    throw py::type_error("density must be a numpy array (float32 or float64, 3-D), got " +
                         py::str(py::type::of(input).attr("__name__")).cast<std::string>());
  const py::array density = py::reinterpret_borrow<py::array>(input);
  if (!py::isinstance<py::array_t<float>>(density) && !py::isinstance<py::array_t<double>>(density))
    throw py::type_error("density must be a float32 or float64 numpy array, got dtype " +
                         py::str(density.dtype()).cast<std::string>());
  if (density.ndim() != 3)
    throw py::value_error("density must be a 3-D array (a grid of voxels), got " + std::to_string(density.ndim()) +
                          " dimension(s)");
  if (axes != "zyx" && axes != "xyz") throw py::value_error("axes must be \"zyx\" or \"xyz\", got \"" + axes + "\"");
  const bool zyx = axes == "zyx";
  glm::ivec3 dims;
  for (int a = 0; a < 3; ++a) {
    const py::ssize_t n = density.shape(a);
    if (n < 1) throw py::value_error("density has an empty axis (shape " + py::str(density.attr("shape")).cast<std::string>() + ")");
    if (n > 1 << 20) throw py::value_error("density axis " + std::to_string(a) + " has " + std::to_string(n) + " voxels");
    dims[zyx ? 2 - a : a] = int(n);
  }
  // The grid budget before any copy (the lattice is the box and one point around it).
  try {
    checkGridBudget(dims + 2, "density array");
  } catch (const UserError& e) {
    PyErr_SetString(gError, e.what());
    throw py::error_already_set();
  }
  glm::dvec3 voxel(1.0), at(0.0);
  if (py::isinstance<py::float_>(voxelSize) || py::isinstance<py::int_>(voxelSize)) voxel = glm::dvec3(voxelSize.cast<double>());
  else {
    auto v = voxelSize.cast<std::vector<double>>();
    if (v.size() != 3) throw py::value_error("voxel_size must be a number or 3 numbers");
    voxel = {v[0], v[1], v[2]};
  }
  auto o = origin.cast<std::vector<double>>();
  if (o.size() != 3) throw py::value_error("origin must be 3 numbers");
  at = {o[0], o[1], o[2]};
  for (int i = 0; i < 3; ++i) {
    if (!(std::isfinite(voxel[i]) && voxel[i] > 0.0)) throw py::value_error("voxel_size must be positive and finite");
    if (!std::isfinite(at[i])) throw py::value_error("origin must be finite");
  }
  // A C-contiguous double copy (any strides in), then x fastest.
  py::array_t<double, py::array::c_style | py::array::forcecast> c(density);
  auto a = std::make_shared<ArrayVolume>();
  a->dims = dims;
  a->values.resize(size_t(dims.x) * size_t(dims.y) * size_t(dims.z));
  const double* src = c.data();
  const size_t s0 = size_t(c.shape(1)) * size_t(c.shape(2)), s1 = size_t(c.shape(2));
  for (size_t i = 0; i < size_t(c.shape(0)); ++i)
    for (size_t j = 0; j < size_t(c.shape(1)); ++j)
      for (size_t k = 0; k < size_t(c.shape(2)); ++k) {
        const double v = src[i * s0 + j * s1 + k];
        if (!std::isfinite(v))
          throw py::value_error("density[" + std::to_string(i) + ", " + std::to_string(j) + ", " + std::to_string(k) +
                                "] is " + (std::isnan(v) ? "NaN" : "infinite"));
        if (std::abs(v) > kMaxVolumeScalar) throw py::value_error("density values must be within 1e38");
        const size_t x = zyx ? k : i, y = j, z = zyx ? i : k;
        a->values[x + size_t(dims.x) * (y + size_t(dims.y) * z)] = float(v);
      }
  a->fileFromIndex = glm::scale(glm::translate(glm::dmat4(1.0), at), voxel);
  return PyVolume{a, "", ""};
}

PyVolume volumeFromVdb(const std::string& path, const std::string& grid) {
  try {
    bool found = false;
    std::string names;
    for (const GridSummary& g : describeVdbFile(path)) {
      found = found || g.name == grid;
      names += (names.empty() ? "" : ", ") + g.name;
    }
    if (!found) fail("{}: no grid named '{}' (grids: {})", path, grid, names.empty() ? "none" : names);
  } catch (const UserError& e) {
    PyErr_SetString(gError, e.what());
    throw py::error_already_set();
  }
  return PyVolume{nullptr, std::filesystem::absolute(path).string(), grid};
}

py::array_t<float> toNumpy(const ImageRGBA& image, int channels = 4, int first = 0) {
  py::array_t<float> out({py::ssize_t(image.height), py::ssize_t(image.width), py::ssize_t(channels)});
  float* dst = out.mutable_data();
  const size_t n = size_t(image.width) * size_t(image.height);
  for (size_t i = 0; i < n; ++i)
    for (int c = 0; c < channels; ++c) dst[i * size_t(channels) + size_t(c)] = image.pixels[i * 4 + size_t(first + c)];
  return out;
}

std::vector<LatticeMesh> meshesOf(const SceneDesc& d) {
  std::vector<LatticeMesh> meshes;
  for (size_t i = 0; i < d.volumes.size(); ++i) meshes.push_back(loadSceneVolume(d.volumes[i], i));
  return meshes;
}

// nebel.Error for whatever a call refuses (UserError) or the device reports.
template <typename F>
auto failing(F&& f) {
  try {
    return f();
  } catch (const UserError& e) {
    PyErr_SetString(gError, e.what());
    throw py::error_already_set();
  } catch (const vk::VulkanError& e) {
    PyErr_SetString(gError, e.what());
    throw py::error_already_set();
  }
}

struct PyRenderer {
  SceneDesc desc;
  PyScene scene;  // a copy: the Python scene may change or go
  std::unique_ptr<vk::Context> ctx;
  std::unique_ptr<Renderer> renderer;
  std::mutex mutex;  // one frame at a time, whichever thread asks
  FrameStats stats;
  double frameMs = 0.0;
  int framesRendered = 0;

  PyRenderer(const PyScene& s, const py::object& device) : desc(s.desc), scene(s) {
    failing([&] {
      if (seriesSteps(desc) > 0) desc = sceneAtStep(desc, 0);
      std::vector<LatticeMesh> meshes = meshesOf(desc);
      std::shared_ptr<const TerrainData> terrain;
      if (desc.terrain.enabled) terrain = std::make_shared<const TerrainData>(loadTerrain(desc));
      vk::ContextOptions co;
      if (!device.is_none()) co.device = py::str(device).cast<std::string>();
      ctx = std::make_unique<vk::Context>(co);
      Renderer::checkFitsDevice(*ctx, desc, desc.image.width, desc.image.height);
      renderer = std::make_unique<Renderer>(*ctx, desc, desc.image.width, desc.image.height, meshes, terrain);
      return 0;
    });
  }

  CameraDesc cameraFrom(const py::object& camera) {
    if (camera.is_none()) return desc.camera;
    // The camera keys through the scene reader: the same validation and messages.
    PyScene s = scene;
    nlohmann::json c = nlohmann::json::parse(jsonText(camera));
    if (!c.is_object()) raiseSceneError("camera: must be an object (position, look_at, up, fov_y_deg, ...)");
    for (auto& [k, v] : c.items()) s.root["camera"][k] = v;
    s.root["camera"].erase("path");
    return readingScene([&] { return s.read(); }).camera;
  }

  py::array_t<float> render(const py::object& camera, int frames) {
    if (frames < 1) throw py::value_error("frames must be at least 1");
    const CameraDesc cam = cameraFrom(camera);
    ImageRGBA image;
    failing([&] {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex);
      double total = 0.0;
      for (int f = 0; f < frames; ++f) {
        auto t0 = std::chrono::steady_clock::now();
        renderer->renderFrame(cam, stats);
        total += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      }
      frameMs = total / frames;
      framesRendered += frames;
      image = renderer->readback();
      if (ctx->validationMessageCount() > 0)
        fail("{} Vulkan validation message(s) while rendering {}", ctx->validationMessageCount(), scene.name);
      for (float v : image.pixels)
        if (!std::isfinite(v)) fail("{}: a pixel value is not finite (a scene value overflows float)", scene.name);
      return 0;
    });
    return toNumpy(image);
  }

  py::dict layers() {
    Renderer::Layers l;
    ImageRGBA beauty;
    failing([&] {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex);
      if (framesRendered == 0) fail("Renderer.layers: render a frame first");
      beauty = renderer->readback();
      l = renderer->renderLayers();
      return 0;
    });
    py::dict d;
    d["beauty"] = toNumpy(beauty);
    d["volumes"] = toNumpy(l.volumes);
    d["fog"] = toNumpy(l.fog);
    d["haze"] = toNumpy(l.hazeScatter, 3);
    d["haze_alpha"] = toNumpy(l.hazeAlpha, 3);
    d["surfaces"] = toNumpy(l.surfaces);
    d["depth"] = toNumpy(l.distance, 1).attr("reshape")(l.distance.height, l.distance.width);
    d["depth_media"] = toNumpy(l.mediaDistance, 1).attr("reshape")(l.mediaDistance.height, l.mediaDistance.width);
    d["transmittance"] = toNumpy(l.transmittance, 3);
    return d;
  }

  py::dict statsDict() {
    std::lock_guard<std::mutex> lock(mutex);
    py::dict d;
    d["device"] = ctx->summary.name;
    d["width"] = desc.image.width;
    d["height"] = desc.image.height;
    d["frames"] = framesRendered;
    d["frame_ms"] = frameMs;
    py::dict passes;
    for (const auto& [name, ms] : stats.passMs) passes[py::str(name)] = ms;
    d["passes"] = passes;
    d["tets"] = stats.tets;
    d["prisms"] = stats.prisms;
    d["triangles"] = stats.triangles;
    d["notices"] = renderer->notices();
    d["device_bytes"] = ctx->liveDeviceBytes();
    d["validation"] = ctx->validationEnabled();
    return d;
  }
};

py::array_t<float> reference(const PyScene& s) {
  ImageRGBA image = failing([&] {
    SceneDesc d = seriesSteps(s.desc) > 0 ? sceneAtStep(s.desc, 0) : s.desc;
    std::vector<LatticeMesh> meshes = meshesOf(d);
    py::gil_scoped_release release;
    return renderReference(d, meshes);
  });
  return toNumpy(image);
}

py::list bench(const PyScene& s, int frames) {
  if (frames < 1) throw py::value_error("frames must be at least 1");
  std::vector<BenchRow> rows = failing([&] {
    auto sceneWith = [&](const std::vector<std::string>& extra) {
      SceneDesc d = s.read(extra);
      return seriesSteps(d) > 0 ? sceneAtStep(d, 0) : d;
    };
    std::vector<LatticeMesh> meshes = meshesOf(sceneWith({}));
    py::gil_scoped_release release;
    vk::ContextOptions co;
    vk::Context ctx(co);
    std::vector<BenchRow> out = benchSweep(ctx, sceneWith, meshes, frames, /*quiet=*/true, s.name);
    if (ctx.validationMessageCount() > 0)
      fail("{} Vulkan validation message(s) while benchmarking {}", ctx.validationMessageCount(), s.name);
    return out;
  });
  py::list out;
  for (const BenchRow& r : rows) {
    py::dict d;
    d["setting"] = r.setting;
    d["overrides"] = r.overrides;
    d["frame_ms"] = r.frameMs;
    d["setup_ms"] = r.setupMs;
    d["tets"] = r.tets;
    d["prisms"] = r.prisms;
    d["triangles"] = r.triangles;
    d["max_err"] = r.maxErr;
    d["rmse"] = r.rmse;
    d["p99_err"] = r.p99Err;
    d["ref_max"] = r.refMax;
    d["reference"] = r.reference;
    out.append(d);
  }
  return out;
}

}  // namespace

PYBIND11_MODULE(nebel, m) {
  m.doc() = "nebel: real-time volumetric fog and clouds on Vulkan (docs/python.md)";
  m.attr("__version__") = kVersion;
  gError = PyErr_NewException("nebel.Error", PyExc_RuntimeError, nullptr);
  gSceneError = PyErr_NewException("nebel.SceneError", gError, nullptr);
  m.attr("Error") = py::handle(gError);
  m.attr("SceneError") = py::handle(gSceneError);

  py::class_<PyVolume>(m, "Volume", "A volume's voxels (in memory) or a file's grid, for Scene.add_volume")
      .def_static("from_numpy", &volumeFromNumpy, py::arg("density"), py::arg("voxel_size") = 1.0,
                  py::arg("origin") = py::make_tuple(0.0, 0.0, 0.0), py::arg("axes") = "zyx",
                  "A float32/float64 3-D array as a volume, copied. axes: \"zyx\" (density[z, y, x], numpy's C order, "
                  "the default) or \"xyz\". Voxel (i, j, k) is at origin + (i, j, k) x voxel_size (metres) in the "
                  "volume's frame (its \"transform\" places it).")
      .def_static("from_vdb", &volumeFromVdb, py::arg("path"), py::arg("grid") = "density")
      .def_property_readonly("shape_xyz", [](const PyVolume& v) {
        if (!v.array) return py::make_tuple();
        return py::make_tuple(v.array->dims.x, v.array->dims.y, v.array->dims.z);
      });

  py::class_<PyScene>(m, "Scene", "A scene, read and checked as `nebel render` reads a scene file")
      .def_static("load", &loadPyScene, py::arg("path"))
      .def_static("from_dict", &sceneFromDict, py::arg("d"), py::arg("base_dir") = py::none(),
                  "A scene from a dict shaped as a scene file; relative paths resolve against base_dir (default: the "
                  "current folder)")
      .def("set", &sceneSet, py::arg("key"), py::arg("value"),
           "As --set key=value: scene.set(\"volumes.0.method\", \"exact\"); SceneError (the scene unchanged) when "
           "the result is not a valid scene")
      .def("add_volume", &sceneAddVolume, py::arg("volume"),
           "Appends a volume with the keys of a scene volume (optics, extinction, emission, transform, ...)")
      .def_property_readonly("width", [](const PyScene& s) { return s.desc.image.width; })
      .def_property_readonly("height", [](const PyScene& s) { return s.desc.image.height; })
      .def_property_readonly("volume_count", [](const PyScene& s) { return s.desc.volumes.size(); })
      .def("to_dict", [](const PyScene& s) {
        return py::module_::import("json").attr("loads")(s.root.dump());
      }, "The scene as written (before set()'s edits)");

  py::class_<PyRenderer>(m, "Renderer", "The GPU renderer of a scene, built once and reused across renders")
      .def(py::init<const PyScene&, const py::object&>(), py::arg("scene"), py::arg("device") = py::none())
      .def("render", &PyRenderer::render, py::arg("camera") = py::none(), py::arg("frames") = 1,
           "Renders `frames` frames and returns the last: float32 H x W x 4, linear radiance, A = 1 - the media's "
           "transmittance (the values nebel render writes to EXR). camera: None (the scene's) or a dict of "
           "camera keys")
      .def("layers", &PyRenderer::layers, "The last frame's render layers as a dict of arrays (README, Render layers)")
      .def_property_readonly("stats", &PyRenderer::statsDict);

  m.def("reference", &reference, py::arg("scene"), "The CPU reference (nebel reference) as float32 H x W x 4");
  m.def("read_exr", [](const std::string& path) {
    ExrLayers e = failing([&] { return readExrLayers(path); });
    py::dict d;
    for (auto& [name, values] : e.channels) {
      py::array_t<float> a({py::ssize_t(e.height), py::ssize_t(e.width)});
      std::copy(values.begin(), values.end(), a.mutable_data());
      d[py::str(name)] = a;
    }
    return d;
  }, py::arg("path"), "An EXR's channels by name (\"R\", \"volumes.A\", \"depth.Z\") as float32 H x W arrays");
  m.def("bench", &bench, py::arg("scene"), py::arg("frames") = 1, "The nebel bench sweep: a list of dicts");
}
