#include "services/simulator/camera/aisle_test_scene.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "services/simulator/camera/camera_renderer.h"
#include "services/simulator/camera/surface_textures.h"

namespace rackscan::sim {
namespace {

constexpr double kUprightWidthM = 0.09;   // along the aisle
constexpr double kUprightDepthM = 0.07;   // across the aisle
constexpr double kBeamDepthM = 0.05;
constexpr double kBeamHeightM = 0.12;
constexpr double kStrutSizeM = 0.04;
constexpr double kFlueGapM = 0.2;         // gap between back-to-back racks
constexpr double kPalletWidthM = 0.8;     // along the aisle
constexpr double kPalletDepthM = 1.2;     // into the rack
constexpr double kPalletHeightM = 0.144;
constexpr int kPalletsPerBay = 3;
constexpr double kLoadClearanceM = 0.25;  // free space between a load and the beam above
constexpr double kBoxGapM = 0.01;
constexpr double kFloorMarginM = 4.0;
constexpr double kWallThicknessM = 0.3;
constexpr double kWallAboveRacksM = 2.0;
constexpr double kLineWidthM = 0.08;
constexpr double kLineHeightM = 0.003;

const Eigen::Vector3f kUprightBlue(0.015f, 0.06f, 0.28f);
const Eigen::Vector3f kUprightGrey(0.22f, 0.23f, 0.24f);
const Eigen::Vector3f kBeamOrange(0.80f, 0.17f, 0.012f);
const Eigen::Vector3f kPalletWood(0.45f, 0.32f, 0.17f);
const Eigen::Vector3f kLineYellow(0.80f, 0.52f, 0.0f);
const Eigen::Vector3f kWallColour(0.50f, 0.49f, 0.45f);
const Eigen::Vector3f kForkliftYellow(0.75f, 0.42f, 0.0f);
const std::array<Eigen::Vector3f, 5> kCardboardColours = {
    Eigen::Vector3f(0.42f, 0.25f, 0.11f), Eigen::Vector3f(0.50f, 0.33f, 0.16f), Eigen::Vector3f(0.34f, 0.20f, 0.085f),
    Eigen::Vector3f(0.46f, 0.30f, 0.15f), Eigen::Vector3f(0.66f, 0.64f, 0.58f)};

// A small deterministic random stream for the scene layout.
class LayoutRandom {
 public:
  explicit LayoutRandom(uint32_t seed) : state_(HashU32(seed ^ 0x3c6ef372u)) {}
  double Uniform(double lo, double hi) {
    state_ = HashU32(state_ + 0x9e3779b9u);
    return lo + (hi - lo) * HashToUnit(state_);
  }
  bool Chance(double p) { return Uniform(0.0, 1.0) < p; }
  uint32_t Next() {
    state_ = HashU32(state_ + 0x9e3779b9u);
    return state_;
  }

 private:
  uint32_t state_;
};

class SceneBuilder {
 public:
  SceneBuilder(Scene* scene, LayoutRandom* random) : scene_(scene), random_(random) {}

  void Add(const Eigen::Vector3d& center, const Eigen::Vector3d& size, double yaw, Material material,
           const Eigen::Vector3f& colour, PrimitiveKind kind = PrimitiveKind::kStatic, int32_t object_id = -1) {
    ScenePrimitive p;
    p.cuboid.center_m = center;
    p.cuboid.size_m = size;
    p.cuboid.yaw_rad = yaw;
    p.material = material;
    p.kind = kind;
    p.object_id = object_id;
    p.base_color = colour;
    p.appearance_seed = random_->Next();
    scene_->primitives.push_back(p);
  }

  // Boxes stacked on a pallet whose top centre is `base`.
  void AddLoad(const Eigen::Vector3d& base, double max_height, int max_layers) {
    const double bx = random_->Uniform(0.25, 0.6);
    const double by = random_->Uniform(0.25, 0.6);
    const double bz = random_->Uniform(0.2, 0.5);
    const int nx = std::max(1, static_cast<int>(kPalletWidthM / (bx + kBoxGapM)));
    const int ny = std::max(1, static_cast<int>(kPalletDepthM / (by + kBoxGapM)));
    const int layers = std::min(max_layers, static_cast<int>(max_height / bz));
    const Eigen::Vector3f colour = kCardboardColours[random_->Next() % kCardboardColours.size()];
    for (int layer = 0; layer < layers; ++layer) {
      for (int iy = 0; iy < ny; ++iy) {
        for (int ix = 0; ix < nx; ++ix) {
          // Top layers are often incomplete.
          if (layer > 0 && random_->Chance(0.15 * layer)) continue;
          const double x = base.x() + (ix - 0.5 * (nx - 1)) * (bx + kBoxGapM) + random_->Uniform(-0.01, 0.01);
          const double y = base.y() + (iy - 0.5 * (ny - 1)) * (by + kBoxGapM) + random_->Uniform(-0.015, 0.015);
          const double z = base.z() + (layer + 0.5) * bz;
          const Eigen::Vector3f tint = colour * static_cast<float>(random_->Uniform(0.94, 1.06));
          Add(Eigen::Vector3d(x, y, z), Eigen::Vector3d(bx, by, bz), random_->Uniform(-0.03, 0.03),
              Material::kCardboard, tint, PrimitiveKind::kBox, next_box_id_++);
        }
      }
    }
  }

  // A rack along +x starting at x0 whose front (aisle side) is at y_front and which extends into the rack
  // towards `into` = +1 (towards +y) or -1.
  void AddRack(double x0, double y_front, double into, const AisleSceneOptions& o) {
    const double height = o.levels * o.level_height_m - 0.3;
    const Eigen::Vector3f upright_colour = random_->Chance(0.75) ? kUprightBlue : kUprightGrey;
    const double y_front_upright = y_front + into * 0.5 * kUprightDepthM;
    const double y_back_upright = y_front + into * (o.rack_depth_m - 0.5 * kUprightDepthM);
    for (int k = 0; k <= o.bays_per_rack; ++k) {
      const double x = x0 + k * o.bay_length_m;
      for (double y : {y_front_upright, y_back_upright}) {
        Add(Eigen::Vector3d(x, y, 0.5 * height), Eigen::Vector3d(kUprightWidthM, kUprightDepthM, height), 0.0,
            Material::kRackUpright, upright_colour);
      }
      for (double strut_z = 0.3; strut_z < height; strut_z += 1.5) {
        Add(Eigen::Vector3d(x, 0.5 * (y_front_upright + y_back_upright), strut_z),
            Eigen::Vector3d(kStrutSizeM * 0.6, o.rack_depth_m - 2.0 * kUprightDepthM, kStrutSizeM), 0.0,
            Material::kRackUpright, upright_colour);
      }
    }
    const double y_center = y_front + into * 0.5 * o.rack_depth_m;
    for (int bay = 0; bay < o.bays_per_rack; ++bay) {
      const double bay_x0 = x0 + bay * o.bay_length_m;
      const double clear = o.bay_length_m - kUprightWidthM;
      for (int level = 0; level < o.levels; ++level) {
        const double floor_z = level * o.level_height_m;
        if (level > 0) {
          for (double y : {y_front + into * 0.5 * kBeamDepthM, y_front + into * (o.rack_depth_m - 0.5 * kBeamDepthM)}) {
            Add(Eigen::Vector3d(bay_x0 + 0.5 * o.bay_length_m, y, floor_z - 0.5 * kBeamHeightM),
                Eigen::Vector3d(clear, kBeamDepthM, kBeamHeightM), 0.0, Material::kRackBeam, kBeamOrange);
          }
        }
        const double gap = (clear - kPalletsPerBay * kPalletWidthM) / (kPalletsPerBay + 1);
        for (int slot = 0; slot < kPalletsPerBay; ++slot) {
          if (!random_->Chance(o.fill_probability)) continue;
          const double x = bay_x0 + 0.5 * kUprightWidthM + gap * (slot + 1) + kPalletWidthM * (slot + 0.5);
          // Some pallets sit deeper in the rack than others.
          const double y = y_center + into * random_->Uniform(-0.03, 0.12);
          Add(Eigen::Vector3d(x, y, floor_z + 0.5 * kPalletHeightM),
              Eigen::Vector3d(kPalletWidthM, kPalletDepthM, kPalletHeightM), 0.0, Material::kPallet,
              kPalletWood * static_cast<float>(random_->Uniform(0.85, 1.1)));
          const bool top_level = level == o.levels - 1;
          const double max_load = (top_level ? 1.4 : o.level_height_m - kBeamHeightM - kLoadClearanceM) - kPalletHeightM;
          AddLoad(Eigen::Vector3d(x, y, floor_z + kPalletHeightM), max_load, o.max_box_layers);
        }
      }
    }
  }

 private:
  Scene* scene_;
  LayoutRandom* random_;
  int32_t next_box_id_ = 0;
};

}  // namespace

Scene MakeAisleScene(const AisleSceneOptions& o) {
  Scene scene;
  LayoutRandom random(o.seed);
  SceneBuilder builder(&scene, &random);
  const double rack_length = o.bays_per_rack * o.bay_length_m;
  const double aisle_pitch = o.aisle_width_m + 2.0 * o.rack_depth_m + kFlueGapM;
  for (int aisle = 0; aisle < o.aisles; ++aisle) {
    const double y = aisle * aisle_pitch;
    builder.AddRack(0.0, y + 0.5 * o.aisle_width_m, +1.0, o);
    builder.AddRack(0.0, y - 0.5 * o.aisle_width_m, -1.0, o);
    for (double side : {-1.0, 1.0}) {
      builder.Add(Eigen::Vector3d(0.5 * rack_length, y + side * (0.5 * o.aisle_width_m - 0.15), 0.5 * kLineHeightM),
                  Eigen::Vector3d(rack_length + 2.0 * kFloorMarginM - 1.0, kLineWidthM, kLineHeightM), 0.0,
                  Material::kFloorMark, kLineYellow);
    }
    // A stop line across the aisle entrance and a bollard.
    builder.Add(Eigen::Vector3d(-1.2, y, 0.5 * kLineHeightM), Eigen::Vector3d(kLineWidthM, o.aisle_width_m - 0.3, kLineHeightM),
                0.0, Material::kFloorMark, kLineYellow);
    builder.Add(Eigen::Vector3d(-0.4, y + 0.5 * o.aisle_width_m - 0.1, 0.5), Eigen::Vector3d(0.14, 0.14, 1.0), 0.0,
                Material::kClutter, kLineYellow);
  }
  if (o.forklift) {
    const double x = 0.6 * rack_length;
    builder.Add(Eigen::Vector3d(x, 0.4, 1.05), Eigen::Vector3d(2.2, 1.1, 2.1), M_PI, Material::kVehicle,
                kForkliftYellow, PrimitiveKind::kVehicle, 1);
    builder.Add(Eigen::Vector3d(x - 1.2, 0.4, 1.2), Eigen::Vector3d(0.15, 0.9, 2.4), 0.0, Material::kVehicle,
                Eigen::Vector3f(0.09f, 0.09f, 0.095f), PrimitiveKind::kVehicle, 1);
  }
  const double y_min = -0.5 * o.aisle_width_m - o.rack_depth_m - kFloorMarginM;
  const double y_max = (o.aisles - 1) * aisle_pitch + 0.5 * o.aisle_width_m + o.rack_depth_m + kFloorMarginM;
  const double x_min = -kFloorMarginM;
  const double x_max = rack_length + kFloorMarginM;
  scene.floor_min_m = Eigen::Vector2d(x_min, y_min);
  scene.floor_max_m = Eigen::Vector2d(x_max, y_max);
  if (o.walls) {
    const double wall_height = o.levels * o.level_height_m + kWallAboveRacksM;
    const double t = kWallThicknessM;
    const double z = 0.5 * wall_height;
    builder.Add(Eigen::Vector3d(x_min - 0.5 * t, 0.5 * (y_min + y_max), z), Eigen::Vector3d(t, y_max - y_min + 2 * t, wall_height),
                0.0, Material::kWall, kWallColour);
    builder.Add(Eigen::Vector3d(x_max + 0.5 * t, 0.5 * (y_min + y_max), z), Eigen::Vector3d(t, y_max - y_min + 2 * t, wall_height),
                0.0, Material::kWall, kWallColour);
    builder.Add(Eigen::Vector3d(0.5 * (x_min + x_max), y_min - 0.5 * t, z), Eigen::Vector3d(x_max - x_min, t, wall_height), 0.0,
                Material::kWall, kWallColour);
    builder.Add(Eigen::Vector3d(0.5 * (x_min + x_max), y_max + 0.5 * t, z), Eigen::Vector3d(x_max - x_min, t, wall_height), 0.0,
                Material::kWall, kWallColour);
  }
  return scene;
}

Rigid3 CameraPoseLookingAlong(double x_m, double y_m, double z_m, double yaw_rad, double pitch_down_rad) {
  Rigid3 world_from_body = Rigid3::Identity();
  world_from_body.translation() = Eigen::Vector3d(x_m, y_m, z_m);
  world_from_body.linear() = (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
                              Eigen::AngleAxisd(pitch_down_rad, Eigen::Vector3d::UnitY()))
                                 .toRotationMatrix();
  return WorldFromCameraOnBody(world_from_body);
}

}  // namespace rackscan::sim
