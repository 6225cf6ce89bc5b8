// The embedded default head: a textured morphable head made from nothing but
// this code, so `posetalk synth` runs on a fresh checkout with no download.
//
// Construction: the skin is a signed-distance model of a head (cranium, jaw,
// cheekbones, brow ridge, nose, lips, chin, ears, eye sockets, neck, blended
// with smooth unions), sampled by projecting a latitude/longitude grid from a
// point inside the head onto the surface. A pocket of extra rows behind the
// lips (teeth, then the dark mouth) keeps the mesh closed while letting the
// lips part; eyeballs sit in the sockets. Modes are smooth, localized
// displacement fields: identity modes reshape (jaw width, nose length, ...),
// expression modes are the movements speech needs (jaw open, pucker, lip
// press, smile, blink, brow raise, ...). The texture (skin, lips, brows,
// hair, iris, teeth, mouth) is painted procedurally in UV space.
//
// Deterministic: the same version of this code gives a bit-identical model.
#pragma once

#include "src/face/morphable_model.h"

namespace posetalk {

MorphableModel makeBuiltinHead();

}  // namespace posetalk
