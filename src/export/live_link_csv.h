// ARKit blendshape curves as CSV in the layout Epic's Live Link Face app
// records (and Unreal's LiveLinkFaceImporter, Blender add-ons and MetaHuman
// tools read): Timecode, BlendShapeCount, the 52 ARKit curves in Apple's
// order, HeadYaw, HeadPitch, HeadRoll, then the eyes' yaw, pitch and roll.
#pragma once

#include <string>
#include <vector>

#include "src/export/take.h"
#include "src/face/arkit_blendshapes.h"

namespace posetalk {

// The curves and how a model's modes drive them: arkitCurveNames() and
// arkitCurveSources() (src/face/arkit_blendshapes.h, which the glTF avatar
// import and synth's retargeting share).

// "HH:MM:SS:FF.mmm", Live Link Face's timecode of frame i: FF the frame in
// its second at the nominal rate (29.97 counts 0-29), .mmm the fraction of
// a frame (0 at an integer rate).
std::string liveLinkTimecode(int64_t frame, double fps);

// The whole CSV: a header and one row per frame. Curves are the
// coefficients as they are (PGFace's lie near 0..1, as ARKit's); HeadYaw,
// HeadPitch, HeadRoll are radians about the scene's y, x and z axes (take.h:
// y up, z towards the camera), so a positive yaw turns the face to the
// image's right; the eye curves are 0 (posetalk's heads move their eyes
// through the eyeLook* modes, which are among the 52).
std::string liveLinkCsvText(const MorphableModel& model, const ExportTake& take);

}  // namespace posetalk
