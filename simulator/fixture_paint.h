// Painting the fixtures of a procedural layout (procedural_layout.h) onto a layer: shaded pipes
// with flanges, hand wheels, cabinets, signs, the cable tray and the smaller gauges. Each skips
// what the painter's layer does not touch, so painting every fixture on every layer is cheap.
#pragma once

#include "simulator/painter.h"
#include "simulator/procedural_layout.h"

namespace wmfc::synth {

void paint_pipe(Painter& p, const Pipe& pipe);
void paint_wheel(Painter& p, const Wheel& w);
void paint_box(Painter& p, const Box& b);  // with its conduit, name plate and warning sign
void paint_sign(Painter& p, const Sign& s);
void paint_tray(Painter& p, const ProceduralLayout& L);  // the tray and its cables
void paint_small_gauge(Painter& p, const SmallGauge& g);

}  // namespace wmfc::synth
