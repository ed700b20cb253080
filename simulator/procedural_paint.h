// Painting a procedural scene (scene.h) onto one raster layer: the wall surface, the drop
// shadows of everything standing off it, the fixtures (fixture_paint.h), the target gauge on its
// mount, and the lighting over all of it, in that order.
#pragma once

#include <cstdint>

#include "simulator/painter.h"
#include "simulator/scene.h"

namespace wmfc::synth {

// Fills the painter's whole layer. `fine`: the layer around the gauge, which also gets a
// per-pixel grain from `seed`; the world-anchored texture is the same on every layer.
void paint_layout(Painter& p, const ProceduralScene& scene, bool fine, std::uint64_t seed);

}  // namespace wmfc::synth
