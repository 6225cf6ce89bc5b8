// The lips close for /p/, /b/ and /m/: an articulatory constraint on a
// learned face, in the spirit of JALI's and production lip-sync's explicit
// bilabial closures.
//
// Why a constraint and not the network alone: PGFace hears PocketSphinx's
// phones, but on the synthetic speakers the recognizer's /p b m/ coincide
// with a real (espeak-ng) bilabial only about half of the time, so the L2
// loss teaches the network the average of "closed" and "open" at a
// recognized bilabial: a half-closed mouth, which a face tracker reads as
// open (on human speech dlib saw the lips shut at 10% of the bilabials).
// A closure is brief (30-100 ms, one to three video frames) and all or
// nothing; the constraint puts it where the recognizer hears it, on the
// video's own frame grid, so no resampling smears it.
//
// The shape: the jaw closes, the lips press (mouthPress 0.5, as the
// synthetic speakers' bilabial viseme), and the controls that part the lips
// (upper lip up, lower lip down, funnel; mouthClose, which shuts the lips
// over an open jaw) give way. Fully: a tracker trained on real faces reads a
// dropped chin as an open mouth even when the lips meet. dlib's mouth
// opening on still renders of the built-in head at 384x384: rest 0.182, jaw
// 0.30 open 0.261, jaw 0.30 with mouthClose shutting the lips over it
// 0.266, the ground truth's closure (jaw at a fifth, 0.06, lips shut) 0.202,
// with the press 0.192, jaw shut and lips pressed 0.168. Weight 1 on the
// frames shown during the phone (at least the frame nearest its middle),
// falling off as exp(-distance / 20 ms) outside.
#pragma once

#include <string>
#include <vector>

#include "src/audio/phone_recognizer.h"

namespace posetalk {

// Closure weight 0..1 per frame (frame i at i/fps) for the bilabials among
// `phones`.
std::vector<float> bilabialClosureWeights(const std::vector<PhoneSegment>& phones, double fps, size_t frames);

// Applies the closures to expression coefficients [frames x names.size()],
// row-major, in place, with `stride` floats between rows and the first
// expression at `offset` (so a [T, identity + expression] array works too).
// Returns false (and changes nothing) if the model has no jawOpen or no
// mouthClose to close the lips with.
bool applyLipClosures(const std::vector<float>& weights, const std::vector<std::string>& expressionNames,
                      float* coefficients, size_t stride, size_t offset);

// The mouth rests in the pauses: PGFace opens it 4-6 frames before speech
// starts (dlib saw the opening rise from 0.20 to 0.23 over the 130 ms
// before an onset), three times the synthetic speakers' 45 ms of
// anticipation, and on recordings with long pauses that opening made the
// mouth lead the sound (an A/V offset of -4 and -5 frames on the Dutch
// voices). For each pause (SIL) of at least 150 ms: weight 1 - exp(-d / 45
// ms) at a distance d inside it from the speech either side, as the
// synthetic speakers' pause viseme blends with its neighbours.
std::vector<float> pauseRestWeights(const std::vector<PhoneSegment>& phones, double fps, size_t frames);

// Moves the jaw and mouth controls (names starting "jaw" or "mouth") to rest
// by the weights; the rest of the face is untouched.
void applyMouthRest(const std::vector<float>& weights, const std::vector<std::string>& expressionNames,
                    float* coefficients, size_t stride, size_t offset);

// Both of the above, rest first, for phones at `fps`: what synth and
// predict apply to PGFace's expression coefficients.
void applyArticulation(const std::vector<PhoneSegment>& phones, double fps, size_t frames,
                       const std::vector<std::string>& expressionNames, float* coefficients, size_t stride,
                       size_t offset);

}  // namespace posetalk
