// A synthetic speaker's personality: the voice espeak-ng speaks with and the
// way the head moves with the speech. Read from small JSON files
// (data/speakers/*.json are the built-in ones), so a new speaker needs no
// code. docs/synthetic-speakers.md describes the generative model the
// numbers drive; every key is optional and has the default below.
#pragma once

#include <string>
#include <vector>

namespace posetalk {

struct SpeakerStyle {
  std::string name;
  std::string json;  // the file's text, kept in the dataset's manifest
  std::string file;  // where it came from, for messages

  // Voice (espeak-ng).
  std::string voice = "en-us";  // espeak-ng voice, optionally with a variant: "en-us+f3"
  int wordsPerMinute = 160;
  int pitch = 50, pitchRange = 50;  // espeak-ng's 0..100
  double pauseMin = 0.25, pauseMax = 1.2;  // silence between utterances, s
  int sentencesMin = 1, sentencesMax = 3;  // sentences per utterance

  // Rest pose: where the head returns in pauses (deg, mm).
  double restPitch = 0, restYaw = 0, restRoll = 0, restTx = 0, restTy = 0, restTz = 650;
  double restTimeConstant = 0.7;  // s, to drift back to rest in a pause
  // Posture while speaking, relative to rest (deg): e.g. a habitual tilt.
  double speakPitch = 0, speakYaw = 0, speakRoll = 0;

  // Nods on stressed syllables.
  double nodProbability = 0.6;  // of nodding on a stressed syllable
  double nodAmplitude = 3;      // deg, positive: down then back
  double nodDuration = 0.4;     // s
  double nodMinInterval = 0.6;  // s, the preferred nod rate's limit
  // How far the choice of the stresses that get a nod, and the nod's depth,
  // follow the syllable's prominence (duration x loudness and F0 above the
  // speaker's median) rather than chance: 0 is a coin at nodProbability, 1
  // the most prominent share nodProbability of the stresses (pitch accents
  // carry the nods: Graf et al. 2002).
  double nodProsody = 0;
  // The head following the voice's F0, deg per semitone: pitch (nodding
  // axis), yaw and roll (Munhall et al. 2004: the head's motion accounts for
  // most of F0's variance).
  double pitchPerSemitone = 0.3, yawPerSemitone = 0, rollPerSemitone = 0;
  // Yaw shifts at phrase boundaries.
  double turnAmplitude = 5;  // deg, standard deviation of a new yaw target
  double turnBias = 0;       // deg, mean of the targets (an asymmetry)
  double turnTimeConstant = 0.35;  // s
  double rollPerYaw = 0.2;   // roll coupled to yaw
  // The chance that a new yaw target lies on the other side of the bias
  // from the head's yaw now (looking from one side to the other): 0.5 is
  // either side at random.
  double turnAlternation = 0.5;
  // A phrase's onset in the pitch axis: the head moves `phraseLiftLead`
  // before the voice (Graf et al. 2002: before it at over 70% of phrase
  // onsets) to phraseLift deg (negative: up) and eases back over
  // phraseLiftDecay, as the voice's F0 declines over the phrase.
  // onsets also swing yaw and roll (a speaker's habitual way).
  double phraseLift = 0, phraseLiftLead = 0.3, phraseLiftDecay = 1.5, phraseSwingYaw = 0, phraseSwingRoll = 0;
  // Overall scale of the speech-driven motion.
  double amplitude = 1;

  // Motion that is not driven by speech: slow sway (Ornstein-Uhlenbeck).
  double swayAngle = 0.5;        // deg, stationary standard deviation
  double swayTranslation = 2;    // mm
  double swayTimeConstant = 1.5; // s
  double neckPivot = 110;        // mm below the head's origin: rotations move the head

  // The tracker's imperfection added to the "tracked" poses (white noise).
  double jitterAngle = 0.3;        // deg
  double jitterTranslation = 0.8;  // mm

  // Face.
  int identitySeed = 1;        // draws the speaker's identity coefficients
  double identityScale = 0.6;  // their standard deviation
  double articulation = 1;     // scales the visemes
  double browOnStress = 0.2;   // brow raise with a nod (0..1)
  double blinkRate = 0.3;      // per second
};

// Parses a style; errors name `file` and the key. `fallbackName` is used
// when the file has no "name" (its stem).
SpeakerStyle parseSpeakerStyle(const std::string& jsonText, const std::string& file, const std::string& fallbackName);
SpeakerStyle readSpeakerStyle(const std::string& path);
// The built-in speakers (data/speakers/*.json, compiled in), in name order.
const std::vector<SpeakerStyle>& builtinSpeakerStyles();

}  // namespace posetalk
