// Frames to disk through OpenImageIO: PNG and JPEG as 8-bit sRGB, EXR as
// linear half float with the AOV passes as extra channels of the same file
// (R G B A, Z, N.X N.Y N.Z, albedo.R albedo.G albedo.B, uv.U uv.V). Written
// under a temporary name and renamed, like every posetalk output.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "renderer/framebuffer.h"

namespace posetalk {

// Throws Error naming the path if the extension is not .png/.jpg/.jpeg/.exr
// or the file cannot be written. PNG gets an alpha channel (the coverage)
// when the framebuffer has the mask AOV; colours already include the background.
void writeFrame(const std::string& path, const Framebuffer& fb);

// An 8-bit RGB image (rows top first) as PNG or JPEG.
void writeRgb8(const std::string& path, const uint8_t* rgb, int width, int height);

// Linear to 8-bit sRGB, as the MP4 writer wants its frames (RGB, rows top first).
void toSrgb8(const Framebuffer& fb, std::vector<uint8_t>& rgb);

}  // namespace posetalk
