// The embedded default head: a textured morphable head made from nothing but
// this code, so `posetalk synth` runs on a fresh checkout with no download.
//
// Construction: the skin is a signed-distance model of a head (cranium and
// its hair, midface, jaw, cheekbones, brow ridge, nose, lips, chin, neck,
// blended with smooth unions; the eyes' fissures cut into it), sampled by
// projecting a latitude/longitude grid from a point inside the head onto
// the surface. A pocket of extra rows behind the lips (teeth, then the dark
// mouth) keeps the skin closed while letting the lips part; eyeballs sit
// behind the fissures; each ear is a sheet of its own (a height field over
// its plane, its border buried in the head). Modes are smooth, localized
// displacement fields: identity modes reshape (jaw width, nose length, ...),
// expression modes are the movements speech needs (jaw open, pucker, lip
// press, smile, blink, brow raise, ...). The texture (skin, lips, brows,
// lash lines, hair, iris, teeth, tongue, mouth) is painted procedurally in
// UV space, and a per-vertex gloss map says where the skin shines.
//
// Deterministic: the same version of this code gives a bit-identical model.
#pragma once

#include "src/face/morphable_model.h"

namespace posetalk {

MorphableModel makeBuiltinHead();

}  // namespace posetalk
