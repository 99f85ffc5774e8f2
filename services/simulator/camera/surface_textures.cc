#include "services/simulator/camera/surface_textures.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace rackscan::sim {
namespace {

// Noise table: kNoiseTexels^2 signed bytes (16 KB, stays in L1 cache) covering one period of kNoisePeriod units.
constexpr int kNoiseTexels = 128;
constexpr int kNoisePeriod = 32;
constexpr float kNoiseByteScale = 1.0f / 127.0f;
constexpr float kNoiseTexelsPerUnit = static_cast<float>(kNoiseTexels) / kNoisePeriod;
constexpr int kNoiseOctaves = 4;

// Cardboard.
constexpr float kCardboardBlobsPerM = 5.0f;       // low-frequency colour variation (20 cm blobs)
constexpr float kCardboardGrainPerM = 37.0f;      // fine mottling
constexpr float kCardboardGrainFeatureM = 0.03f;
constexpr float kCorrugationPeriodM = 0.008f;     // flute pitch seen through the liner
constexpr float kCreaseWidthM = 0.006f;           // darkened band along box edges
constexpr float kSeamHalfWidthM = 0.002f;         // gap between the top flaps
constexpr float kLabelMarginFraction = 0.08f;
constexpr float kLabelTextPitchM = 0.012f;
constexpr float kLabelWordPitchM = 0.018f;
constexpr int kBarcodeModules = 38;
constexpr float kPrintCellUM = 0.025f;
constexpr float kPrintCellVM = 0.03f;

// Racks and pallets.
constexpr float kUprightHolePitchM = 0.05f;
constexpr float kUprightHoleWidthM = 0.012f;
constexpr float kUprightHoleHeightM = 0.025f;
constexpr float kSteelEdgeWidthM = 0.004f;
constexpr float kPalletBoardPitchM = 0.13f;
constexpr float kPalletGapM = 0.03f;
constexpr float kPalletDeckBoardM = 0.022f;
constexpr float kPalletBlockWidthM = 0.10f;
constexpr float kPalletMaxHeightM = 0.3f;  // taller "pallets" are drawn without the block pattern

// Floor and walls.
constexpr float kFloorBlobsPerM = 0.35f;
constexpr float kFloorGrainPerM = 3.0f;
constexpr float kFloorJointWidthM = 0.005f;
constexpr float kWallBlockHeightM = 0.2f;
constexpr float kWallBlockLengthM = 0.4f;
constexpr float kWallMortarM = 0.012f;
constexpr float kWallDadoHeightM = 1.0f;

inline float Clamp01(float x) { return std::min(1.0f, std::max(0.0f, x)); }

// 1 while a feature of size feature_m spans at least two pixels, 0 once it is below about two thirds of a
// pixel: used to fade patterns to their mean instead of aliasing.
inline float Resolved(float feature_m, float footprint_m) { return Clamp01(1.5f - footprint_m / feature_m); }

// x modulo period in [0, period); period is usually a constant, so 1 / period folds away.
inline float PositiveFmod(float x, float period) {
  const float inv = 1.0f / period;
  return x - period * static_cast<float>(FloorToInt(x * inv));
}

// A cheap periodic ripple in [-1, 1] with period 1 in t (a parabolic stand-in for cos(2 pi t)).
inline float Ripple(float t) {
  const float x = t - static_cast<float>(FloorToInt(t)) - 0.5f;
  return 8.0f * x * x - 1.0f;
}

// Darkening towards the face border: 1 inside, 1 - depth at the edge.
inline float EdgeShade(const SurfaceSample& s, float width_m, float depth) {
  const float edge = std::min(std::min(s.u_m, s.size_u_m - s.u_m), std::min(s.v_m, s.size_v_m - s.v_m));
  const float width = std::max(width_m, s.footprint_m * 0.9f);
  const float t = Clamp01(edge / width);
  return 1.0f - depth * (1.0f - t * t);
}

inline bool IsSide(CuboidFace face) { return face != CuboidFace::kTop && face != CuboidFace::kBottom; }
inline bool IsXFace(CuboidFace face) { return face == CuboidFace::kPlusX || face == CuboidFace::kMinusX; }
inline bool IsYFace(CuboidFace face) { return face == CuboidFace::kPlusY || face == CuboidFace::kMinusY; }
inline uint8_t FaceBit(CuboidFace face) { return static_cast<uint8_t>(1u << static_cast<int>(face)); }

float LatticeValue(int x, int y, int period, uint32_t octave) {
  const uint32_t ix = static_cast<uint32_t>(((x % period) + period) % period);
  const uint32_t iy = static_cast<uint32_t>(((y % period) + period) % period);
  return HashToUnit(HashCombine(HashCombine(0x51ed270bu + octave, ix), iy)) * 2.0f - 1.0f;
}

std::array<int8_t, kNoiseTexels * kNoiseTexels> BuildNoiseTable() {
  std::array<float, kNoiseTexels * kNoiseTexels> table{};
  float max_abs = 1e-6f;
  for (int j = 0; j < kNoiseTexels; ++j) {
    for (int i = 0; i < kNoiseTexels; ++i) {
      float value = 0.0f;
      float amplitude = 1.0f;
      for (int octave = 0; octave < kNoiseOctaves; ++octave) {
        const int frequency = 1 << octave;
        const int period = kNoisePeriod * frequency;
        const float x = static_cast<float>(i) / kNoiseTexelsPerUnit * frequency;
        const float y = static_cast<float>(j) / kNoiseTexelsPerUnit * frequency;
        const int x0 = static_cast<int>(std::floor(x));
        const int y0 = static_cast<int>(std::floor(y));
        float fx = x - x0;
        float fy = y - y0;
        fx = fx * fx * (3.0f - 2.0f * fx);
        fy = fy * fy * (3.0f - 2.0f * fy);
        const auto oct = static_cast<uint32_t>(octave);
        const float top = LatticeValue(x0, y0, period, oct) * (1.0f - fx) + LatticeValue(x0 + 1, y0, period, oct) * fx;
        const float bottom =
            LatticeValue(x0, y0 + 1, period, oct) * (1.0f - fx) + LatticeValue(x0 + 1, y0 + 1, period, oct) * fx;
        value += amplitude * (top * (1.0f - fy) + bottom * fy);
        amplitude *= 0.5f;
      }
      table[j * kNoiseTexels + i] = value;
      max_abs = std::max(max_abs, std::fabs(value));
    }
  }
  std::array<int8_t, kNoiseTexels * kNoiseTexels> bytes{};
  for (size_t i = 0; i < table.size(); ++i) bytes[i] = static_cast<int8_t>(std::lround(127.0f * table[i] / max_abs));
  return bytes;
}

const std::array<int8_t, kNoiseTexels * kNoiseTexels>& NoiseTable() {
  static const auto* const table = new std::array<int8_t, kNoiseTexels * kNoiseTexels>(BuildNoiseTable());
  return *table;
}

// Bilinear lookup in the noise table (the hot path: no initialisation guard).
inline float SampleNoise(const int8_t* table, float x, float y) {
  const float tx = x * kNoiseTexelsPerUnit;
  const float ty = y * kNoiseTexelsPerUnit;
  const int ix = FloorToInt(tx);
  const int iy = FloorToInt(ty);
  const float fx = tx - static_cast<float>(ix);
  const float fy = ty - static_cast<float>(iy);
  constexpr int kMask = kNoiseTexels - 1;
  const int x0 = ix & kMask;
  const int y0 = iy & kMask;
  const int x1 = (x0 + 1) & kMask;
  const int8_t* row0 = table + y0 * kNoiseTexels;
  const int8_t* row1 = table + ((y0 + 1) & kMask) * kNoiseTexels;
  const float a = row0[x0], b = row0[x1], c = row1[x0], d = row1[x1];
  const float top = a + (b - a) * fx;
  const float bottom = c + (d - c) * fx;
  return (top + (bottom - top) * fy) * kNoiseByteScale;
}

Rgb LabelAlbedo(const SurfaceAppearance& a, float lu, float lv, float w, float h, float footprint) {
  const Rgb paper{0.80f, 0.80f, 0.76f};
  const float margin = kLabelMarginFraction * h;
  // Text block: short dark dashes in rows.
  if (lv > margin && lv < 0.38f * h && lu > margin && lu < w - margin) {
    const int line = static_cast<int>((lv - margin) / kLabelTextPitchM);
    const float in_line = PositiveFmod(lv - margin, kLabelTextPitchM) / kLabelTextPitchM;
    const int word = static_cast<int>(lu / kLabelWordPitchM);
    const bool ink = in_line < 0.55f && (HashCombine(a.seed, static_cast<uint32_t>(line * 64 + word)) & 3u) != 0u;
    const float contrast = Resolved(kLabelTextPitchM * 0.5f, footprint);
    const float ink_mean = 0.35f;  // share of the text block that is ink
    const float coverage = (ink ? 1.0f : 0.0f) * contrast + ink_mean * (1.0f - contrast);
    return Mix(paper, Rgb{0.08f, 0.08f, 0.08f}, coverage);
  }
  // Barcode: vertical bars with guard bars at both ends.
  if (lv > 0.45f * h && lv < 0.92f * h && lu > margin && lu < w - margin) {
    const float module = (w - 2.0f * margin) / kBarcodeModules;
    const int k = std::min(kBarcodeModules - 1, static_cast<int>((lu - margin) / module));
    bool bar;
    if (k < 2) {
      bar = k == 0;
    } else if (k >= kBarcodeModules - 2) {
      bar = k == kBarcodeModules - 1;
    } else {
      bar = (HashCombine(a.seed ^ 0xb4c0deu, static_cast<uint32_t>(k)) & 1u) != 0u;
    }
    const float contrast = Resolved(module, footprint);
    const float coverage = (bar ? 1.0f : 0.0f) * contrast + 0.5f * (1.0f - contrast);
    return Mix(paper, Rgb{0.02f, 0.02f, 0.02f}, coverage);
  }
  return paper;
}

Rgb CardboardAlbedo(const SurfaceAppearance& a, const SurfaceSample& s) {
  const float blobs = SampleNoise(a.noise, s.u_m * kCardboardBlobsPerM + a.noise_offset_u,
                                    s.v_m * kCardboardBlobsPerM + a.noise_offset_v);
  const float grain_contrast = Resolved(kCardboardGrainFeatureM, s.footprint_m);
  const float grain = grain_contrast > 0.0f ? SampleNoise(a.noise, s.u_m * kCardboardGrainPerM + a.noise_offset_v,
                                                          s.v_m * kCardboardGrainPerM + a.noise_offset_u) *
                                                  grain_contrast
                                            : 0.0f;
  Rgb c = a.base;
  const float brightness = 1.0f + 0.08f * blobs + 0.05f * grain;
  c = Rgb{c.r * (brightness + 0.02f * blobs), c.g * brightness, c.b * (brightness - 0.03f * blobs)};

  const bool side = IsSide(s.face);
  if (side && s.footprint_m < 0.75f * kCorrugationPeriodM) {
    const float flutes = Ripple(s.u_m * (1.0f / kCorrugationPeriodM));
    c = c * (1.0f + 0.035f * flutes * Resolved(kCorrugationPeriodM * 0.5f, s.footprint_m));
  }

  // Flap seam and packing tape.
  if (s.face == CuboidFace::kTop) {
    const float across = a.tape_along_x ? s.v_m : s.u_m;
    const float across_size = a.tape_along_x ? s.size_v_m : s.size_u_m;
    const float seam = std::fabs(across - 0.5f * across_size);
    if (seam < std::max(kSeamHalfWidthM, 0.5f * s.footprint_m)) {
      c = c * (1.0f - 0.45f * Clamp01(2.0f * kSeamHalfWidthM / std::max(s.footprint_m, 2.0f * kSeamHalfWidthM)));
    }
  }
  if (a.has_tape) {
    const float half = 0.5f * a.tape_width_m;
    bool on_tape = false;
    const bool end_face = a.tape_along_x ? IsXFace(s.face) : IsYFace(s.face);
    const bool cross_end_face = a.tape_along_x ? IsYFace(s.face) : IsXFace(s.face);
    if (s.face == CuboidFace::kTop) {
      const float across = a.tape_along_x ? s.v_m : s.u_m;
      const float across_size = a.tape_along_x ? s.size_v_m : s.size_u_m;
      on_tape = std::fabs(across - 0.5f * across_size) < half;
      if (a.has_cross_tape) {
        const float along = a.tape_along_x ? s.u_m : s.v_m;
        const float along_size = a.tape_along_x ? s.size_u_m : s.size_v_m;
        on_tape |= std::fabs(along - 0.5f * along_size) < half;
      }
    } else if (end_face || (a.has_cross_tape && cross_end_face)) {
      on_tape = std::fabs(s.u_m - 0.5f * s.size_u_m) < half && s.v_m > s.size_v_m - a.tape_drop_m;
    }
    if (on_tape) {
      // Tape is smooth and slightly glossy: little of the cardboard grain shows through.
      c = Mix(c, a.tape_color * (1.0f + 0.03f * blobs), 0.85f);
    }
  }

  if (side && (a.label_face_mask & FaceBit(s.face))) {
    const float w = std::min(a.label_width_m, 0.7f * s.size_u_m);
    const float h = std::min(a.label_height_m, 0.6f * s.size_v_m);
    const float cu = std::clamp(a.label_center_u_fraction * s.size_u_m, 0.5f * w + 0.02f * s.size_u_m,
                                s.size_u_m - 0.5f * w - 0.02f * s.size_u_m);
    const float cv = std::clamp(a.label_center_v_fraction * s.size_v_m, 0.5f * h + 0.05f * s.size_v_m,
                                s.size_v_m - 0.5f * h - 0.05f * s.size_v_m);
    const float lu = s.u_m - (cu - 0.5f * w);
    const float lv = (cv + 0.5f * h) - s.v_m;
    if (lu >= 0.0f && lu < w && lv >= 0.0f && lv < h) return LabelAlbedo(a, lu, lv, w, h, s.footprint_m);
  }

  if (side && (a.print_face_mask & FaceBit(s.face))) {
    const float u0 = a.print_u0_fraction * s.size_u_m;
    const float v0 = a.print_v0_fraction * s.size_v_m;
    const float pw = 0.35f * s.size_u_m;
    const float ph = 0.18f * s.size_v_m;
    if (s.u_m > u0 && s.u_m < u0 + pw && s.v_m > v0 && s.v_m < v0 + ph) {
      const int cell_u = static_cast<int>((s.u_m - u0) / kPrintCellUM);
      const int cell_v = static_cast<int>((s.v_m - v0) / kPrintCellVM);
      const bool ink = (HashCombine(a.seed ^ 0x9a1e7u, static_cast<uint32_t>(cell_v * 97 + cell_u)) % 5u) < 3u;
      const float contrast = Resolved(kPrintCellUM, s.footprint_m);
      const float coverage = 0.8f * ((ink ? 1.0f : 0.0f) * contrast + 0.6f * (1.0f - contrast));
      c = Mix(c, a.print_color, coverage);
    }
  }
  return c * EdgeShade(s, kCreaseWidthM, 0.3f);
}

Rgb RackUprightAlbedo(const SurfaceAppearance& a, const SurfaceSample& s) {
  Rgb c = a.base * (1.0f + 0.04f * SampleNoise(a.noise, s.u_m * 3.0f + a.noise_offset_u, s.v_m * 3.0f));
  if (IsSide(s.face)) {
    const bool in_column = std::fabs(s.u_m - 0.5f * s.size_u_m) < 0.5f * kUprightHoleWidthM;
    const bool in_slot = PositiveFmod(s.v_m, kUprightHolePitchM) < kUprightHoleHeightM;
    const float contrast = Resolved(kUprightHoleWidthM, s.footprint_m);
    const float coverage = (in_column && in_slot ? 1.0f : 0.0f) * contrast;
    c = Mix(c, Rgb{0.01f, 0.01f, 0.012f}, coverage * 0.9f);
  }
  return c * EdgeShade(s, kSteelEdgeWidthM, 0.45f);
}

Rgb RackBeamAlbedo(const SurfaceAppearance& a, const SurfaceSample& s) {
  Rgb c = a.base * (1.0f + 0.04f * SampleNoise(a.noise, s.u_m * 2.0f + a.noise_offset_u, s.v_m * 9.0f));
  if (IsSide(s.face) && s.v_m > 0.62f * s.size_v_m && s.v_m < 0.70f * s.size_v_m) c = c * 0.72f;
  return c * EdgeShade(s, kSteelEdgeWidthM, 0.4f);
}

Rgb PalletAlbedo(const SurfaceAppearance& a, const SurfaceSample& s) {
  const float grain = SampleNoise(a.noise, s.u_m * 1.5f + a.noise_offset_u, s.v_m * 25.0f + a.noise_offset_v);
  Rgb c = a.base * (1.0f + 0.14f * grain);
  const Rgb gap{0.015f, 0.012f, 0.01f};
  if (IsSide(s.face) && s.size_v_m < kPalletMaxHeightM) {
    const bool deck = s.v_m > s.size_v_m - kPalletDeckBoardM || s.v_m < kPalletDeckBoardM;
    const bool block = s.u_m < kPalletBlockWidthM || s.u_m > s.size_u_m - kPalletBlockWidthM ||
                       std::fabs(s.u_m - 0.5f * s.size_u_m) < 0.5f * kPalletBlockWidthM;
    if (!deck && !block) return gap;
    if (block && !deck) c = c * 0.8f;  // end grain of the blocks
  } else if (s.face == CuboidFace::kTop) {
    const bool in_gap = PositiveFmod(s.v_m, kPalletBoardPitchM) > kPalletBoardPitchM - kPalletGapM;
    const float contrast = Resolved(kPalletGapM, s.footprint_m);
    c = Mix(c, gap, (in_gap ? 1.0f : 0.0f) * contrast);
  }
  return c * EdgeShade(s, kCreaseWidthM, 0.3f);
}

Rgb WallAlbedo(const SurfaceAppearance& a, const SurfaceSample& s) {
  Rgb c = a.base * (1.0f + 0.05f * SampleNoise(a.noise, s.u_m * 0.8f + a.noise_offset_u, s.v_m * 0.8f));
  if (IsSide(s.face)) {
    if (s.v_m < kWallDadoHeightM) c = c * Rgb{0.55f, 0.62f, 0.70f};  // painted lower band
    const int row = FloorToInt(s.v_m * (1.0f / kWallBlockHeightM));
    const float shift = (row & 1) ? 0.5f * kWallBlockLengthM : 0.0f;
    const bool mortar = PositiveFmod(s.v_m, kWallBlockHeightM) < kWallMortarM ||
                        PositiveFmod(s.u_m + shift, kWallBlockLengthM) < kWallMortarM;
    c = c * (1.0f - 0.15f * (mortar ? 1.0f : 0.0f) * Resolved(kWallMortarM, s.footprint_m));
  }
  return c;
}

Rgb VehicleAlbedo(const SurfaceAppearance& a, const SurfaceSample& s) {
  Rgb c = a.base * (1.0f + 0.03f * SampleNoise(a.noise, s.u_m * 2.0f + a.noise_offset_u, s.v_m * 2.0f));
  if (IsSide(s.face)) {
    if (s.v_m < 0.22f * s.size_v_m) return Rgb{0.025f, 0.025f, 0.025f};  // chassis and wheels
    if (s.v_m > 0.55f * s.size_v_m && s.v_m < 0.9f * s.size_v_m && s.u_m > 0.15f * s.size_u_m &&
        s.u_m < 0.55f * s.size_u_m) {
      return Rgb{0.03f, 0.035f, 0.04f};  // cab window
    }
  } else if (s.face == CuboidFace::kTop) {
    c = c * 0.6f;
  }
  return c * EdgeShade(s, kCreaseWidthM, 0.4f);
}

}  // namespace

uint32_t HashU32(uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352du;
  x ^= x >> 15;
  x *= 0x846ca68bu;
  x ^= x >> 16;
  return x;
}

float TileableNoise(float x, float y) { return SampleNoise(NoiseTable().data(), x, y); }

SurfaceAppearance MakeSurfaceAppearance(const ScenePrimitive& primitive) {
  SurfaceAppearance a;
  a.material = primitive.material;
  a.base = Rgb{primitive.base_color.x(), primitive.base_color.y(), primitive.base_color.z()};
  a.seed = HashU32(primitive.appearance_seed ^ 0x6a09e667u);
  a.noise = NoiseTable().data();
  uint32_t h = a.seed;
  auto next_unit = [&h]() {
    h = HashU32(h + 0x9e3779b9u);
    return HashToUnit(h);
  };
  a.noise_offset_u = next_unit() * kNoisePeriod;
  a.noise_offset_v = next_unit() * kNoisePeriod;
  if (primitive.material != Material::kCardboard) return a;

  // Per-box tint on top of the world's base colour: cardboard differs from batch to batch.
  const float tint = 0.88f + 0.24f * next_unit();
  a.base = a.base * tint;
  a.tape_along_x = primitive.cuboid.size_m.x() >= primitive.cuboid.size_m.y();
  a.has_tape = next_unit() < 0.85f;
  a.has_cross_tape = next_unit() < 0.12f;
  a.tape_width_m = next_unit() < 0.7f ? 0.048f : 0.072f;
  a.tape_drop_m = 0.05f + 0.05f * next_unit();
  const float tape_kind = next_unit();
  if (tape_kind < 0.55f) {
    a.tape_color = Rgb{0.42f, 0.24f, 0.075f};  // brown packing tape
  } else if (tape_kind < 0.8f) {
    a.tape_color = a.base * 1.12f;  // clear tape: shinier cardboard
  } else if (tape_kind < 0.93f) {
    a.tape_color = Rgb{0.72f, 0.72f, 0.68f};  // white tape
  } else {
    a.tape_color = Rgb{0.55f, 0.08f, 0.05f};  // red "fragile" tape
  }
  // Labels on one opposite pair of side faces (so the aisle side often shows one), sometimes on a third face.
  if (next_unit() < 0.8f) {
    const bool long_faces = next_unit() < 0.6f;
    const bool x_pair = a.tape_along_x ? !long_faces : long_faces;  // the ±y faces are the long ones along x
    a.label_face_mask = x_pair ? (FaceBit(CuboidFace::kPlusX) | FaceBit(CuboidFace::kMinusX))
                               : (FaceBit(CuboidFace::kPlusY) | FaceBit(CuboidFace::kMinusY));
    if (next_unit() < 0.25f) {
      a.label_face_mask |= x_pair ? FaceBit(CuboidFace::kPlusY) : FaceBit(CuboidFace::kPlusX);
    }
  }
  a.label_center_u_fraction = 0.25f + 0.5f * next_unit();
  a.label_center_v_fraction = 0.3f + 0.45f * next_unit();
  a.label_width_m = 0.10f + 0.06f * next_unit();
  a.label_height_m = 0.07f + 0.05f * next_unit();
  if (next_unit() < 0.4f) {
    a.print_face_mask = static_cast<uint8_t>(~a.label_face_mask & 0x0fu);
    if (a.print_face_mask == 0) a.print_face_mask = 0x0f;
    const float ink = next_unit();
    a.print_color = ink < 0.5f ? Rgb{0.03f, 0.03f, 0.03f} : (ink < 0.75f ? Rgb{0.02f, 0.06f, 0.25f}
                                                                           : Rgb{0.35f, 0.02f, 0.02f});
    a.print_u0_fraction = 0.08f + 0.5f * next_unit();
    a.print_v0_fraction = 0.45f + 0.3f * next_unit();
  }
  return a;
}

Rgb CuboidAlbedo(const SurfaceAppearance& appearance, const SurfaceSample& sample) {
  switch (appearance.material) {
    case Material::kCardboard:
      return CardboardAlbedo(appearance, sample);
    case Material::kRackUpright:
      return RackUprightAlbedo(appearance, sample);
    case Material::kRackBeam:
      return RackBeamAlbedo(appearance, sample);
    case Material::kPallet:
      return PalletAlbedo(appearance, sample);
    case Material::kWall:
      return WallAlbedo(appearance, sample);
    case Material::kVehicle:
      return VehicleAlbedo(appearance, sample);
    case Material::kFloorMark:
      return appearance.base *
             (0.92f + 0.1f * SampleNoise(appearance.noise, sample.u_m * 2.0f + appearance.noise_offset_u, sample.v_m * 2.0f));
    case Material::kFloor:
    case Material::kClutter:
      break;
  }
  return appearance.base *
         (1.0f + 0.1f * SampleNoise(appearance.noise, sample.u_m * 4.0f + appearance.noise_offset_u, sample.v_m * 4.0f)) *
         EdgeShade(sample, kCreaseWidthM, 0.3f);
}

Rgb FloorAlbedo(const Rgb& floor_color, float x_m, float y_m, float footprint_m, float joint_spacing_m) {
  const int8_t* noise = NoiseTable().data();
  const float blobs = SampleNoise(noise, x_m * kFloorBlobsPerM, y_m * kFloorBlobsPerM);
  const float grain_contrast = Resolved(1.0f / kFloorGrainPerM, footprint_m);
  const float grain =
      grain_contrast > 0.0f
          ? SampleNoise(noise, x_m * kFloorGrainPerM + 17.0f, y_m * kFloorGrainPerM + 5.0f) * grain_contrast
          : 0.0f;
  Rgb c = floor_color * (1.0f + 0.12f * blobs + 0.06f * grain);
  if (joint_spacing_m > 0.0f) {
    const float dx = std::fabs(PositiveFmod(x_m + 0.5f * joint_spacing_m, joint_spacing_m) - 0.5f * joint_spacing_m);
    const float dy = std::fabs(PositiveFmod(y_m + 0.5f * joint_spacing_m, joint_spacing_m) - 0.5f * joint_spacing_m);
    const float half_width = std::max(kFloorJointWidthM, 0.5f * footprint_m);
    if (std::min(dx, dy) < half_width) {
      // A joint thinner than a pixel only darkens the pixel by its coverage.
      const float coverage = std::min(1.0f, 2.0f * kFloorJointWidthM / (2.0f * half_width));
      c = c * (1.0f - 0.5f * coverage);
    }
  }
  return c;
}

}  // namespace rackscan::sim
