#include "services/simulator/world.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace rackscan::sim {
namespace {

// Structural dimensions, metres.
constexpr double kWallThicknessM = 0.2;
constexpr double kUprightSizeM = 0.08;
constexpr double kBeamHeightM = 0.12;
constexpr double kBeamDepthM = 0.05;
constexpr double kTieSizeM = 0.05;
constexpr double kPalletHeightM = 0.144;
constexpr double kPalletLengthM = 0.8;    // along the beam
constexpr double kPalletDepthMarginM = 0.1;  // pallet depth = rack depth - this
constexpr double kHeadroomM = 0.12;       // free space kept above the highest box of a level
constexpr double kTopLevelHeightM = 1.3;  // storage height of the top level (no beam above it)
constexpr double kFloorMarkWidthM = 0.08;
constexpr double kFloorMarkHeightM = 0.003;
constexpr double kMinBoxSideM = 0.25;
constexpr double kMaxBoxYawRad = 0.06;
constexpr double kBoxEdgeOverhangM = 0.02;  // a box "at the edge" sticks out this much
constexpr double kLowPalletStackPitchM = 1.3;
constexpr double kColumnSideM = 0.5;
// The sweep's return leg runs this far from the front end wall (clear of the clutter against it), metres.
constexpr double kReturnLegFromWallM = 2.2;

// Colours, linear RGB.
const Eigen::Vector3f kWallColor(0.55f, 0.56f, 0.58f);
const Eigen::Vector3f kUprightColor(0.04f, 0.12f, 0.45f);
const Eigen::Vector3f kBeamColor(0.85f, 0.22f, 0.02f);
const Eigen::Vector3f kPalletColor(0.42f, 0.27f, 0.12f);
const Eigen::Vector3f kFloorMarkColor(0.85f, 0.62f, 0.02f);
const Eigen::Vector3f kColumnColor(0.65f, 0.65f, 0.6f);

Cuboid MakeCuboid(double cx, double cy, double cz, double sx, double sy, double sz, double yaw = 0.0) {
  Cuboid c;
  c.center_m = Eigen::Vector3d(cx, cy, cz);
  c.size_m = Eigen::Vector3d(sx, sy, sz);
  c.yaw_rad = yaw;
  return c;
}

// A cuboid from its floor-plan box and vertical extent.
Cuboid BoxFromBounds(double x0, double x1, double y0, double y1, double z0, double z1) {
  return MakeCuboid(0.5 * (x0 + x1), 0.5 * (y0 + y1), 0.5 * (z0 + z1), x1 - x0, y1 - y0, z1 - z0);
}

class Builder {
 public:
  Builder(uint64_t seed, const WarehouseOptions& options) : rng_(seed), options_(options) {}

  double Uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  bool Chance(double p) { return Uniform(0.0, 1.0) < p; }
  int UniformInt(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(rng_); }
  uint32_t Seed() { return static_cast<uint32_t>(rng_()); }

  void Add(Warehouse* w, const Cuboid& cuboid, Material material, const Eigen::Vector3f& color,
           PrimitiveKind kind = PrimitiveKind::kStatic, int32_t id = -1) {
    ScenePrimitive p;
    p.cuboid = cuboid;
    p.material = material;
    p.kind = kind;
    p.object_id = id;
    p.base_color = color;
    p.appearance_seed = Seed();
    w->static_scene.primitives.push_back(p);
  }

  Eigen::Vector3f CardboardColor() {
    const double r = Uniform(0.0, 1.0);
    if (r < 0.08) {  // white / bleached boxes
      const float v = static_cast<float>(Uniform(0.6, 0.8));
      return Eigen::Vector3f(v, v, v * 0.95f);
    }
    if (r < 0.14) {  // printed, coloured boxes
      return Eigen::Vector3f(static_cast<float>(Uniform(0.05, 0.6)), static_cast<float>(Uniform(0.05, 0.4)),
                             static_cast<float>(Uniform(0.05, 0.5)));
    }
    const float base = static_cast<float>(Uniform(0.7, 1.0));  // kraft brown, light to dark
    return Eigen::Vector3f(0.42f * base, 0.24f * base, 0.10f * base);
  }

  std::mt19937_64& rng() { return rng_; }
  const WarehouseOptions& options() const { return options_; }

 private:
  std::mt19937_64 rng_;
  WarehouseOptions options_;
};

absl::Status ValidateOptions(const WarehouseOptions& o) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (o.rack_rows < 1 || o.bays_per_row < 1 || o.levels < 1 || o.slots_per_bay < 1) {
    return absl::InvalidArgumentError("rack_rows, bays_per_row, levels and slots_per_bay must all be >= 1");
  }
  if (o.rack_rows > 64 || o.bays_per_row > 99 || o.levels > 9 || o.slots_per_bay > 6) {
    return absl::InvalidArgumentError(
        "warehouse too large: at most 64 rack rows, 99 bays per row, 9 levels, 6 slots per bay");
  }
  if (!positive(o.bay_width_m) || !positive(o.rack_depth_m) || !positive(o.level_pitch_m) ||
      !positive(o.aisle_width_m) || !positive(o.cross_aisle_m) || !positive(o.side_lane_m) ||
      !positive(o.low_pallet_row_m) || !positive(o.obstacle_band_m) || !positive(o.wall_height_m)) {
    return absl::InvalidArgumentError("every length in WarehouseOptions must be finite and > 0");
  }
  if (o.level_pitch_m - kBeamHeightM - kPalletHeightM - kHeadroomM < kMinBoxSideM) {
    return absl::InvalidArgumentError(absl::StrCat("level_pitch_m ", o.level_pitch_m,
                                                   " leaves no room for a box; use at least ",
                                                   kBeamHeightM + kPalletHeightM + kHeadroomM + kMinBoxSideM));
  }
  if ((o.bay_width_m - kUprightSizeM) / o.slots_per_bay < kMinBoxSideM + 0.05 ||
      o.rack_depth_m - kPalletDepthMarginM < kMinBoxSideM) {
    return absl::InvalidArgumentError("bays too narrow or racks too shallow for the slots");
  }
  if (!(o.empty_slot_probability >= 0.0 && o.empty_slot_probability <= 1.0)) {
    return absl::InvalidArgumentError("empty_slot_probability must be in [0, 1]");
  }
  if (o.num_vehicles < 0 || o.num_clutter < 0 || o.num_columns < 0) {
    return absl::InvalidArgumentError("num_vehicles, num_clutter and num_columns must be >= 0");
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<WarehousePreset> ParseWarehousePreset(std::string_view name) {
  if (name == "small") return WarehousePreset::kSmall;
  if (name == "medium") return WarehousePreset::kMedium;
  if (name == "large") return WarehousePreset::kLarge;
  return absl::InvalidArgumentError(absl::StrCat("unknown warehouse preset '", std::string(name), "'; use small, medium or large"));
}

std::string WarehousePresetName(WarehousePreset preset) {
  switch (preset) {
    case WarehousePreset::kSmall: return "small";
    case WarehousePreset::kMedium: return "medium";
    case WarehousePreset::kLarge: return "large";
  }
  return "small";
}

std::string VehicleKindName(VehicleKind kind) {
  switch (kind) {
    case VehicleKind::kForklift: return "forklift";
    case VehicleKind::kTugger: return "tugger";
    case VehicleKind::kCart: return "cart";
  }
  return "cart";
}

WarehouseOptions OptionsForPreset(WarehousePreset preset) {
  WarehouseOptions o;
  switch (preset) {
    case WarehousePreset::kSmall:
      o.rack_rows = 2; o.bays_per_row = 4; o.levels = 3; o.num_vehicles = 2; o.num_clutter = 4; o.num_columns = 1;
      break;
    case WarehousePreset::kMedium:
      o.rack_rows = 5; o.bays_per_row = 6; o.levels = 4; o.empty_slot_probability = 0.35; o.num_vehicles = 4; o.num_clutter = 10; o.num_columns = 3;
      break;
    case WarehousePreset::kLarge:
      o.rack_rows = 8; o.bays_per_row = 14; o.levels = 5; o.num_vehicles = 7; o.num_clutter = 18; o.num_columns = 5;
      break;
  }
  return o;
}

absl::StatusOr<Warehouse> GenerateWarehouse(uint64_t seed, WarehousePreset preset) {
  return GenerateWarehouse(seed, OptionsForPreset(preset), preset);
}

absl::StatusOr<Warehouse> GenerateWarehouse(uint64_t seed, const WarehouseOptions& options, WarehousePreset preset) {
  if (absl::Status status = ValidateOptions(options); !status.ok()) return status;
  const WarehouseOptions& o = options;
  Builder b(seed, o);
  Warehouse w;
  w.seed = seed;
  w.preset = preset;
  w.options = o;

  const int rows = o.rack_rows;
  const double rack_length_m = o.bays_per_row * o.bay_width_m;
  const double x_rack_start = o.cross_aisle_m;
  const double x_rack_end = x_rack_start + rack_length_m;
  const double floor_x = x_rack_end + o.cross_aisle_m;
  const double y_first_aisle = o.side_lane_m + o.low_pallet_row_m;
  const double row_pitch = o.aisle_width_m + o.rack_depth_m;
  const double y_last_aisle_end = y_first_aisle + (rows + 1) * o.aisle_width_m + rows * o.rack_depth_m;
  const double floor_y = y_last_aisle_end + o.obstacle_band_m;
  w.static_scene.floor_min_m = Eigen::Vector2d(0.0, 0.0);
  w.static_scene.floor_max_m = Eigen::Vector2d(floor_x, floor_y);

  // Walls, outside the floor rectangle.
  const double h = o.wall_height_m;
  const double t = kWallThicknessM;
  b.Add(&w, BoxFromBounds(-t, floor_x + t, -t, 0.0, 0.0, h), Material::kWall, kWallColor);
  b.Add(&w, BoxFromBounds(-t, floor_x + t, floor_y, floor_y + t, 0.0, h), Material::kWall, kWallColor);
  b.Add(&w, BoxFromBounds(-t, 0.0, 0.0, floor_y, 0.0, h), Material::kWall, kWallColor);
  b.Add(&w, BoxFromBounds(floor_x, floor_x + t, 0.0, floor_y, 0.0, h), Material::kWall, kWallColor);

  // Aisles and their floor marks (a yellow line along each edge).
  for (int a = 1; a <= rows + 1; ++a) {
    const double y0 = y_first_aisle + (a - 1) * row_pitch;
    Aisle aisle;
    aisle.aisle = a;
    aisle.center_y_m = y0 + 0.5 * o.aisle_width_m;
    aisle.x_min_m = x_rack_start;
    aisle.x_max_m = x_rack_end;
    aisle.width_m = o.aisle_width_m;
    w.aisles.push_back(aisle);
    for (double edge_y : {y0 + 0.15, y0 + o.aisle_width_m - 0.15}) {
      b.Add(&w, MakeCuboid(0.5 * (x_rack_start + x_rack_end), edge_y, 0.5 * kFloorMarkHeightM, rack_length_m,
                           kFloorMarkWidthM, kFloorMarkHeightM),
            Material::kFloorMark, kFloorMarkColor);
    }
  }

  // Rack rows with their locations, pallets and boxes.
  const double pallet_depth = o.rack_depth_m - kPalletDepthMarginM;
  const double slot_width = (o.bay_width_m - kUprightSizeM) / o.slots_per_bay;
  const double pallet_length = std::min(kPalletLengthM, slot_width - 0.05);
  const double upright_height = (o.levels - 1) * o.level_pitch_m + kTopLevelHeightM * 0.8;
  int32_t next_box_id = 1;
  for (int r = 1; r <= rows; ++r) {
    const double y0 = y_first_aisle + o.aisle_width_m + (r - 1) * row_pitch;
    const double y1 = y0 + o.rack_depth_m;
    RackRow row;
    row.rack = r;
    row.front_aisle = r;
    row.back_aisle = r + 1;
    row.footprint = BoxFromBounds(x_rack_start, x_rack_end, y0, y1, 0.0, upright_height);
    w.racks.push_back(row);
    // Frames: two uprights per bay boundary and two depth ties.
    for (int bay = 0; bay <= o.bays_per_row; ++bay) {
      const double x = x_rack_start + bay * o.bay_width_m;
      const double xc = std::clamp(x, x_rack_start + 0.5 * kUprightSizeM, x_rack_end - 0.5 * kUprightSizeM);
      for (double yc : {y0 + 0.5 * kUprightSizeM, y1 - 0.5 * kUprightSizeM}) {
        b.Add(&w, MakeCuboid(xc, yc, 0.5 * upright_height, kUprightSizeM, kUprightSizeM, upright_height),
              Material::kRackUpright, kUprightColor);
      }
      for (double zc : {0.3, upright_height - 0.1}) {
        b.Add(&w, MakeCuboid(xc, 0.5 * (y0 + y1), zc, kTieSizeM, o.rack_depth_m - 2 * kUprightSizeM, kTieSizeM),
              Material::kRackUpright, kUprightColor);
      }
    }
    for (int bay = 1; bay <= o.bays_per_row; ++bay) {
      const double bx0 = x_rack_start + (bay - 1) * o.bay_width_m + 0.5 * kUprightSizeM;
      const double bx1 = x_rack_start + bay * o.bay_width_m - 0.5 * kUprightSizeM;
      for (int level = 1; level <= o.levels; ++level) {
        const double z_floor = (level - 1) * o.level_pitch_m;
        const bool top = level == o.levels;
        const double z_ceiling = top ? z_floor + kTopLevelHeightM : z_floor + o.level_pitch_m - kBeamHeightM;
        if (level > 1) {
          for (double yc : {y0 + 0.5 * kBeamDepthM, y1 - 0.5 * kBeamDepthM}) {
            b.Add(&w, MakeCuboid(0.5 * (bx0 + bx1), yc, z_floor - 0.5 * kBeamHeightM, bx1 - bx0, kBeamDepthM,
                                 kBeamHeightM),
                  Material::kRackBeam, kBeamColor);
          }
        }
        RackLocation location;
        location.aisle = r;
        location.rack = r;
        location.level = level;
        location.bin = bay;
        location.location_code = absl::StrFormat("A%02d-R%02d-L%d-B%02d", r, r, level, bay);
        location.volume = BoxFromBounds(bx0, bx1, y0, y1, z_floor, z_ceiling);
        w.locations.push_back(location);

        const double max_box_height = z_ceiling - z_floor - kPalletHeightM - kHeadroomM;
        for (int slot = 0; slot < o.slots_per_bay; ++slot) {
          if (b.Chance(o.empty_slot_probability)) continue;
          const double sx = bx0 + (slot + 0.5) * slot_width;
          const double yc = 0.5 * (y0 + y1);
          b.Add(&w, MakeCuboid(sx, yc, z_floor + 0.5 * kPalletHeightM, pallet_length, pallet_depth, kPalletHeightM),
                Material::kPallet, kPalletColor);
          const double z_base = z_floor + kPalletHeightM;
          // The boxes of this slot as (x offset, length, width, height, z base) before the depth placement.
          struct Piece { double dx, lx, ly, lz, z0; };
          std::vector<Piece> pieces;
          const double pattern = b.Uniform(0.0, 1.0);
          if (pattern < 0.4) {
            pieces.push_back({0.0, b.Uniform(0.55, pallet_length), b.Uniform(0.5, pallet_depth),
                              b.Uniform(std::min(0.4, max_box_height), max_box_height), z_base});
          } else if (pattern < 0.75) {
            const double half = 0.5 * pallet_length - 0.02;
            for (int side : {-1, 1}) {
              const double lx = b.Uniform(kMinBoxSideM, half);
              const double lz = b.Uniform(kMinBoxSideM, std::max(kMinBoxSideM, std::min(0.8, max_box_height)));
              pieces.push_back({side * 0.5 * (half + 0.02), lx, b.Uniform(0.35, std::min(0.8, pallet_depth)), lz,
                                z_base});
              if (z_base + 2 * lz - z_base < max_box_height && b.Chance(0.35)) {  // a second box on top
                const double top_lx = b.Uniform(kMinBoxSideM, lx);
                const double top_lz = b.Uniform(kMinBoxSideM, std::max(kMinBoxSideM, max_box_height - lz));
                if (lz + top_lz <= max_box_height) {
                  pieces.push_back({side * 0.5 * (half + 0.02), top_lx, b.Uniform(0.3, pieces.back().ly), top_lz,
                                    z_base + lz});
                }
              }
            }
          } else {
            pieces.push_back({b.Uniform(-0.15, 0.15), b.Uniform(kMinBoxSideM, 0.45), b.Uniform(kMinBoxSideM, 0.45),
                              b.Uniform(kMinBoxSideM, std::max(kMinBoxSideM, std::min(0.45, max_box_height))),
                              z_base});
          }
          // Depth placement for the whole slot: centred, pushed to the back, or at the front edge.
          const double placement = b.Uniform(0.0, 1.0);
          for (const Piece& piece : pieces) {
            double by = yc;
            if (placement < 0.25) {
              by = y1 - 0.5 * piece.ly - 0.03;  // deep
            } else if (placement < 0.5) {
              by = y0 + 0.5 * piece.ly - kBoxEdgeOverhangM;  // at the front edge
            } else {
              by = yc + b.Uniform(-0.05, 0.05);
            }
            BoxTruth box;
            box.id = next_box_id++;
            box.cuboid = MakeCuboid(sx + piece.dx, by, piece.z0 + 0.5 * piece.lz, piece.lx, piece.ly, piece.lz,
                                    b.Uniform(-kMaxBoxYawRad, kMaxBoxYawRad));
            box.location_code = location.location_code;
            box.slot = slot;
            w.boxes.push_back(box);
            b.Add(&w, box.cuboid, Material::kCardboard, b.CardboardColor(), PrimitiveKind::kBox, box.id);
          }
        }
      }
    }
  }

  // The low pallet row between the side lane and aisle 1: stacks of 5..8 empty pallets (0.7..1.2 m high),
  // one primitive per pallet so they look like stacked pallets rather than blocks.
  for (double x = x_rack_start + 0.5 * kLowPalletStackPitchM; x < x_rack_end; x += kLowPalletStackPitchM) {
    const int layers = b.UniformInt(5, 8);
    const double jitter_x = b.Uniform(-0.04, 0.04);
    for (int layer = 0; layer < layers; ++layer) {
      b.Add(&w,
            MakeCuboid(x + jitter_x + b.Uniform(-0.02, 0.02), o.side_lane_m + 0.5 * o.low_pallet_row_m,
                       (layer + 0.5) * kPalletHeightM, 1.2, std::min(0.8, o.low_pallet_row_m), kPalletHeightM,
                       b.Uniform(-0.02, 0.02)),
            Material::kPallet, kPalletColor);
    }
  }

  // Building columns in the obstacle band, and clutter there and along the end walls.
  const double band_y = y_last_aisle_end + 0.5 * o.obstacle_band_m;
  for (int i = 0; i < o.num_columns; ++i) {
    const double x = x_rack_start + (i + 0.5) * rack_length_m / o.num_columns;
    const Cuboid column = MakeCuboid(x, band_y, 0.5 * h, kColumnSideM, kColumnSideM, h);
    b.Add(&w, column, Material::kWall, kColumnColor);
    w.columns.push_back(column);
  }
  for (int i = 0; i < o.num_clutter; ++i) {
    double cx = 0.0;
    double cy = 0.0;
    if (i % 2 == 0) {  // in the obstacle band
      cx = b.Uniform(x_rack_start, x_rack_end);
      cy = band_y + b.Uniform(-0.2, 0.2);
    } else {  // against an end wall
      cx = b.Chance(0.5) ? b.Uniform(0.4, 0.8) : floor_x - b.Uniform(0.4, 0.8);
      cy = b.Uniform(y_first_aisle, y_last_aisle_end);
    }
    const int kind = b.UniformInt(0, 3);
    Eigen::Vector3d size;
    Eigen::Vector3f color;
    switch (kind) {
      case 0: size = {0.6, 0.6, 1.0}; color = {0.05f, 0.3f, 0.08f}; break;    // waste bin
      case 1: size = {0.58, 0.58, 0.9}; color = {0.5f, 0.04f, 0.03f}; break;  // drum
      case 2: size = {0.6, 0.4, b.Uniform(0.3, 1.2)}; color = {0.1f, 0.2f, 0.6f}; break;  // plastic crates
      default: size = {0.5, 0.12, 2.4}; color = {0.7f, 0.7f, 0.72f}; break;  // ladder against the wall
    }
    b.Add(&w, MakeCuboid(cx, cy, 0.5 * size.z(), size.x(), size.y(), size.z(), b.Uniform(-0.3, 0.3)),
          Material::kClutter, color);
  }

  // Scripted vehicles: a forklift loop around a rack row, a tugger around several rows, a cart around the low
  // pallet row; further vehicles cycle through the kinds. Every loop drives with the flow of the AGV sweep
  // (odd aisles +x, even aisles -x; +y on the cross-aisle centre lanes, -y on the lanes along the end walls),
  // so vehicles and AGVs never meet head-on.
  const double x_front_turn = 0.5 * o.cross_aisle_m;
  const double x_back_turn = floor_x - 0.5 * o.cross_aisle_m;
  const double x_return = std::min(x_front_turn, kReturnLegFromWallM);
  const double x_back_return = std::max(x_back_turn, floor_x - kReturnLegFromWallM);
  // A loop between two lines, the lower one driven +x (lower_plus_x) or -x.
  auto loop = [&](double y_low, double y_high, bool lower_plus_x) -> std::vector<Eigen::Vector2d> {
    if (lower_plus_x) {
      return {{x_return, y_low}, {x_back_turn, y_low}, {x_back_turn, y_high}, {x_return, y_high}};
    }
    return {{x_back_return, y_low}, {x_front_turn, y_low}, {x_front_turn, y_high}, {x_back_return, y_high}};
  };
  for (int i = 0; i < o.num_vehicles; ++i) {
    VehicleScript v;
    v.id = kVehicleIdBase + i + 1;
    // The i % 3 slot gives the route: a rack row, several rows, the low pallet row; the slot's kind the body,
    // but for the low pallet row's loop, whose body is the option's.
    const auto body = [&b, &v](VehicleKind kind) {
      v.kind = kind;
      switch (kind) {
        case VehicleKind::kForklift:
          v.size_m = {2.3, 1.15, 2.2};
          v.base_speed_mps = b.Uniform(0.9, 1.4);
          v.color = {0.85f, 0.55f, 0.02f};
          break;
        case VehicleKind::kTugger:
          v.size_m = {1.8, 0.95, 1.4};
          v.base_speed_mps = b.Uniform(1.2, 1.8);
          v.color = {0.1f, 0.35f, 0.1f};
          break;
        case VehicleKind::kCart:
          v.size_m = {1.2, 0.8, 0.9};
          v.base_speed_mps = b.Uniform(0.6, 1.0);
          v.color = {0.6f, 0.6f, 0.65f};
          break;
      }
    };
    switch (static_cast<VehicleKind>(i % 3)) {
      case VehicleKind::kForklift: {
        const int row = b.UniformInt(1, rows);
        v.route_waypoints = loop(w.aisles[static_cast<size_t>(row - 1)].center_y_m,
                                 w.aisles[static_cast<size_t>(row)].center_y_m, row % 2 == 1);
        body(VehicleKind::kForklift);
        break;
      }
      case VehicleKind::kTugger: {
        // Aisle 1 (+x) and the outermost aisle that runs -x.
        const int upper = rows % 2 == 1 ? rows + 1 : rows;
        v.route_waypoints = loop(w.aisles.front().center_y_m, w.aisles[static_cast<size_t>(upper - 1)].center_y_m, true);
        body(VehicleKind::kTugger);
        break;
      }
      case VehicleKind::kCart:
        v.route_waypoints = loop(0.5 * o.side_lane_m, w.aisles.front().center_y_m, false);
        body(o.low_row_vehicle);
        break;
    }
    double loop_length = 0.0;
    for (size_t k = 0; k < v.route_waypoints.size(); ++k) {
      loop_length += (v.route_waypoints[(k + 1) % v.route_waypoints.size()] - v.route_waypoints[k]).norm();
    }
    v.start_s_m = b.Uniform(0.0, loop_length);
    v.speed_variation = b.Chance(0.5) ? b.Uniform(0.2, 0.5) : 0.0;
    v.speed_period_s = b.Uniform(10.0, 30.0);
    v.phase_rad = b.Uniform(0.0, 2.0 * M_PI);
    w.vehicles.push_back(v);
  }

  // The AGV sweep: serpentine through aisles 1..R+1 with U-turns in the cross aisles, then back to the
  // start of aisle 1. The return leg runs along the front end wall (x_return), outside the U-turn arcs, so
  // AGVs on the loop never meet head-on. With an even number of rows the serpentine ends at the back, and
  // the loop comes back along the back end wall (x_back_return) and through aisle R a second time, in the
  // direction of its first visit.
  for (int a = 0; a <= rows; ++a) {
    const double y = w.aisles[static_cast<size_t>(a)].center_y_m;
    const double x_start = a == 0 ? x_return : (a % 2 == 0 ? x_front_turn : x_back_turn);
    const double x_end = a % 2 == 0 ? x_back_turn : x_front_turn;
    w.sweep_route.emplace_back(x_start, y);
    w.sweep_route.emplace_back(a == rows ? (a % 2 == 1 ? x_return : x_back_return) : x_end, y);
  }
  if (rows % 2 == 0) {
    const double y = w.aisles[static_cast<size_t>(rows - 1)].center_y_m;
    w.sweep_route.emplace_back(x_back_return, y);
    w.sweep_route.emplace_back(x_return, y);
  }
  // The closing leg runs along x_return back to the start of aisle 1.
  return w;
}

nlohmann::json CuboidToJson(const Cuboid& cuboid) {
  return nlohmann::json{{"center_m", {cuboid.center_m.x(), cuboid.center_m.y(), cuboid.center_m.z()}},
                        {"size_m", {cuboid.size_m.x(), cuboid.size_m.y(), cuboid.size_m.z()}},
                        {"yaw_rad", cuboid.yaw_rad}};
}

nlohmann::json LayoutToJson(const Warehouse& w) {
  nlohmann::json racks = nlohmann::json::array();
  for (const RackRow& r : w.racks) {
    racks.push_back({{"rack", r.rack}, {"front_aisle", r.front_aisle}, {"back_aisle", r.back_aisle},
                     {"footprint", CuboidToJson(r.footprint)}});
  }
  nlohmann::json aisles = nlohmann::json::array();
  for (const Aisle& a : w.aisles) {
    aisles.push_back({{"aisle", a.aisle}, {"center_y_m", a.center_y_m}, {"x_min_m", a.x_min_m},
                      {"x_max_m", a.x_max_m}, {"width_m", a.width_m}});
  }
  nlohmann::json columns = nlohmann::json::array();
  for (const Cuboid& column : w.columns) columns.push_back(CuboidToJson(column));
  nlohmann::json locations = nlohmann::json::array();
  for (const RackLocation& l : w.locations) {
    locations.push_back({{"location_code", l.location_code}, {"aisle", l.aisle}, {"rack", l.rack},
                         {"level", l.level}, {"bin", l.bin}, {"volume", CuboidToJson(l.volume)}});
  }
  return nlohmann::json{
      {"format", "rackscan.warehouse_layout.v1"},
      {"frame", "map"},
      {"seed", w.seed},
      {"preset", WarehousePresetName(w.preset)},
      {"floor", {{"min_m", {w.static_scene.floor_min_m.x(), w.static_scene.floor_min_m.y()}},
                 {"max_m", {w.static_scene.floor_max_m.x(), w.static_scene.floor_max_m.y()}}}},
      {"location_code_format", "A<aisle>-R<rack>-L<level>-B<bin>"},
      {"racks", racks},
      {"columns", columns},
      {"aisles", aisles},
      {"locations", locations}};
}

nlohmann::json GroundTruthToJson(const Warehouse& w) {
  nlohmann::json boxes = nlohmann::json::array();
  for (const BoxTruth& box : w.boxes) {
    boxes.push_back({{"id", box.id}, {"location_code", box.location_code}, {"slot", box.slot},
                     {"cuboid", CuboidToJson(box.cuboid)}});
  }
  nlohmann::json vehicles = nlohmann::json::array();
  for (const VehicleScript& v : w.vehicles) {
    nlohmann::json route = nlohmann::json::array();
    for (const Eigen::Vector2d& p : v.route_waypoints) route.push_back({p.x(), p.y()});
    vehicles.push_back({{"id", v.id}, {"kind", VehicleKindName(v.kind)},
                        {"size_m", {v.size_m.x(), v.size_m.y(), v.size_m.z()}}, {"route_waypoints_m", route},
                        {"base_speed_mps", v.base_speed_mps}, {"speed_variation", v.speed_variation}});
  }
  return nlohmann::json{{"format", "rackscan.ground_truth.v1"}, {"frame", "map"}, {"seed", w.seed},
                        {"preset", WarehousePresetName(w.preset)}, {"boxes", boxes}, {"vehicles", vehicles}};
}

}  // namespace rackscan::sim
