#ifndef RACKSCAN_SERVICES_SIMULATOR_CAMERA_SURFACE_TEXTURES_H_
#define RACKSCAN_SERVICES_SIMULATOR_CAMERA_SURFACE_TEXTURES_H_

// Procedural surface albedo for the camera renderer: cardboard (colour noise, corrugation, creased edges,
// packing tape, shipping labels with barcode stripes, printed marks), rack steel, pallet wood, concrete floor
// with joints, painted floor marks, block walls, vehicles. Every pattern is a pure function of the
// primitive's appearance_seed and the surface coordinates, so renders are reproducible. Patterns finer than
// the pixel footprint fade to their mean instead of aliasing.

#include <cstdint>

#include "services/simulator/scene.h"

namespace rackscan::sim {

// Linear RGB.
struct Rgb {
  float r = 0.0f;
  float g = 0.0f;
  float b = 0.0f;
};

inline Rgb operator*(const Rgb& c, float s) { return Rgb{c.r * s, c.g * s, c.b * s}; }
inline Rgb operator*(const Rgb& a, const Rgb& b) { return Rgb{a.r * b.r, a.g * b.g, a.b * b.b}; }
inline Rgb operator+(const Rgb& a, const Rgb& b) { return Rgb{a.r + b.r, a.g + b.g, a.b + b.b}; }
inline Rgb Mix(const Rgb& a, const Rgb& b, float t) {
  return Rgb{a.r + (b.r - a.r) * t, a.g + (b.g - a.g) * t, a.b + (b.b - a.b) * t};
}

// Which face of a cuboid, in the cuboid's own axes (x along its yaw, z up).
enum class CuboidFace : uint8_t { kPlusX = 0, kMinusX, kPlusY, kMinusY, kTop, kBottom };
constexpr int kCuboidFaceCount = 6;

// Where on a face a pixel lands. Side faces: u runs horizontally left to right as seen from outside, v up from
// the bottom edge. Top and bottom faces: u along the cuboid's x axis, v along its y axis. Metres.
struct SurfaceSample {
  CuboidFace face = CuboidFace::kTop;
  float u_m = 0.0f;
  float v_m = 0.0f;
  float size_u_m = 0.0f;  // face extent along u
  float size_v_m = 0.0f;  // face extent along v
  float footprint_m = 0.0f;  // size of one pixel on the surface
};

// The per-primitive texture parameters drawn from ScenePrimitive::appearance_seed (tape, labels, print, tint).
struct SurfaceAppearance {
  Material material = Material::kClutter;
  Rgb base;
  uint32_t seed = 0;
  const int8_t* noise = nullptr;  // the shared noise table (set by MakeSurfaceAppearance)
  float noise_offset_u = 0.0f;
  float noise_offset_v = 0.0f;
  // Cardboard only.
  bool tape_along_x = true;  // tape runs along the cuboid's longer horizontal axis
  bool has_tape = false;
  bool has_cross_tape = false;
  float tape_width_m = 0.048f;
  float tape_drop_m = 0.07f;  // how far the tape reaches down the end faces
  Rgb tape_color;
  uint8_t label_face_mask = 0;  // bit i: a label on CuboidFace i
  float label_center_u_fraction = 0.5f;
  float label_center_v_fraction = 0.5f;
  float label_width_m = 0.15f;
  float label_height_m = 0.10f;
  uint8_t print_face_mask = 0;  // bit i: a printed mark on CuboidFace i
  Rgb print_color;
  float print_u0_fraction = 0.1f;
  float print_v0_fraction = 0.6f;
};

// Draws the appearance of one primitive from its material, base colour, cuboid size and appearance_seed.
SurfaceAppearance MakeSurfaceAppearance(const ScenePrimitive& primitive);

// Albedo (linear RGB, 0..1) of a cuboid primitive's surface at `sample`.
Rgb CuboidAlbedo(const SurfaceAppearance& appearance, const SurfaceSample& sample);

// Albedo of the concrete floor at world (x, y), with expansion joints every joint_spacing_m (0 = none).
Rgb FloorAlbedo(const Rgb& floor_color, float x_m, float y_m, float footprint_m, float joint_spacing_m);

// A smooth tileable noise in [-1, 1] (four octaves of value noise, stored as bytes), period 32 units in x and y.
float TileableNoise(float x, float y);

// 32-bit integer hash (good avalanche); the basis of all procedural variation.
uint32_t HashU32(uint32_t value);
inline uint32_t HashCombine(uint32_t seed, uint32_t value) { return HashU32(seed ^ (value + 0x9e3779b9u + (seed << 6))); }
// floor(x) as an int for |x| < 2^31, without the slow generic floor of baseline x86-64 (no SSE4.1).
inline int FloorToInt(float x) {
  const int truncated = static_cast<int>(x);
  return truncated - (x < static_cast<float>(truncated) ? 1 : 0);
}

// A float in [0, 1) from a hash.
inline float HashToUnit(uint32_t hash) { return static_cast<float>(hash >> 8) * (1.0f / 16777216.0f); }

}  // namespace rackscan::sim

#endif  // RACKSCAN_SERVICES_SIMULATOR_CAMERA_SURFACE_TEXTURES_H_
