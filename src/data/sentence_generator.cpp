#include "src/data/sentence_generator.h"

#include <cctype>
#include <vector>

namespace posetalk {
namespace {

using Words = std::vector<const char*>;

const Words kSubjects = {"I", "we", "you", "they", "my sister", "the neighbours", "our teacher", "the old man",
                         "a friend of mine", "the children", "my brother", "the doctor", "everyone", "nobody",
                         "the mayor", "her uncle", "the pilot", "the baker", "my grandmother", "the students",
                         "the engineer", "a stranger", "the manager", "his cousin", "the gardener"};
const Words kVerbsPast = {"found", "painted", "borrowed", "remembered", "carried", "described", "repaired",
                          "ordered", "visited", "forgot", "cooked", "washed", "sold", "bought", "opened",
                          "watched", "followed", "planted", "built", "moved", "explained", "answered",
                          "noticed", "counted", "packed", "chose", "measured", "cleaned", "lost", "wrote"};
const Words kVerbsBase = {"find", "paint", "borrow", "remember", "carry", "describe", "repair", "order", "visit",
                          "cook", "wash", "sell", "buy", "open", "watch", "follow", "plant", "build", "move",
                          "explain", "answer", "notice", "count", "pack", "choose", "measure", "clean", "write"};
const Words kAdjectives = {"small", "heavy", "bright", "quiet", "broken", "yellow", "enormous", "wooden", "famous",
                           "curious", "ancient", "shiny", "careful", "strange", "gentle", "modern", "narrow",
                           "purple", "frozen", "lovely", "muddy", "noisy", "simple", "golden", "tired"};
const Words kNouns = {"boat", "garden", "letter", "piano", "window", "bicycle", "kitchen", "mountain", "river",
                      "bridge", "blanket", "camera", "forest", "lantern", "map", "orange", "pocket", "ribbon",
                      "shovel", "tomato", "umbrella", "violin", "wagon", "basket", "candle", "doorway", "engine",
                      "feather", "guitar", "hammer", "island", "jacket", "kettle", "ladder", "mirror", "notebook",
                      "pebble", "rabbit", "saddle", "teapot", "village", "whistle", "bottle", "cabinet", "museum"};
const Words kPlaces = {"in the morning", "after lunch", "near the station", "at the market", "by the lake",
                       "on Sunday", "last winter", "behind the school", "before the storm", "during the concert",
                       "at midnight", "in the attic", "along the coast", "under the bridge", "at the airport",
                       "in the city", "every summer", "on the way home", "at the end of the street", "yesterday"};
const Words kAdverbs = {"slowly", "quickly", "happily", "carefully", "suddenly", "quietly", "probably",
                        "certainly", "finally", "honestly", "really", "almost", "nearly", "rarely", "always"};
const Words kOpeners = {"Well", "Actually", "You know", "Of course", "To be honest", "In fact", "Anyway",
                        "Believe it or not", "Apparently", "Luckily", "Sadly", "Meanwhile", "Oh"};
const Words kJoiners = {"and then", "but", "so", "because", "while", "although", "until", "and after that"};
const Words kExclaims = {"What a day", "How wonderful", "That was amazing", "Unbelievable", "What a surprise",
                         "Thank goodness", "How strange", "Not again", "That is fantastic", "Oh dear"};
const Words kQuestionStarts = {"Did you know that", "Have you heard that", "Do you think", "Is it true that",
                               "Why do you think", "Can you believe"};
const Words kTimes = {"seven", "twelve", "twenty", "three hundred", "fifteen", "forty", "ninety", "a thousand",
                      "eight", "sixty"};

const char* pick(Random& r, const Words& w) { return w[r.below(w.size())]; }

std::string object(Random& r) {
  std::string o = r.chance(0.5) ? "the " : (r.chance(0.5) ? "a " : "my ");
  if (r.chance(0.6)) o += std::string(pick(r, kAdjectives)) + " ";
  std::string s = o + pick(r, kNouns);
  if (s.rfind("a ", 0) == 0 && std::string("aeiou").find(s[2]) != std::string::npos) s.insert(1, "n");
  return s;
}

std::string clause(Random& r) {
  std::string c = std::string(pick(r, kSubjects)) + " ";
  if (r.chance(0.3)) c += std::string(pick(r, kAdverbs)) + " ";
  c += std::string(pick(r, kVerbsPast)) + " " + object(r);
  if (r.chance(0.5)) c += std::string(" ") + pick(r, kPlaces);
  return c;
}

std::string capitalized(std::string s) {
  if (!s.empty()) s[0] = char(std::toupper(static_cast<unsigned char>(s[0])));
  return s;
}

}  // namespace

std::string randomSentence(Random& r) {
  const double kind = r.uniform();
  if (kind < 0.40) {  // a statement, maybe with an opener and a second clause
    std::string s;
    if (r.chance(0.3)) s = std::string(pick(r, kOpeners)) + ", ";
    s += clause(r);
    if (r.chance(0.5)) s += std::string(", ") + pick(r, kJoiners) + " " + clause(r);
    return capitalized(s) + ".";
  }
  if (kind < 0.60) {  // a question
    if (r.chance(0.5)) return std::string(pick(r, kQuestionStarts)) + " " + clause(r) + "?";
    return "Would you " + std::string(pick(r, kVerbsBase)) + " " + object(r) + " " + pick(r, kPlaces) + "?";
  }
  if (kind < 0.72) return std::string(pick(r, kExclaims)) + "! " + capitalized(clause(r)) + ".";
  if (kind < 0.86) {  // a list: pauses at every comma
    std::string s = capitalized(pick(r, kSubjects)) + " " + pick(r, kVerbsPast) + " " + object(r) + ", " +
                    object(r) + ", and " + object(r);
    return s + ".";
  }
  return capitalized(clause(r)) + ", and it cost " + pick(r, kTimes) + " pounds.";
}

}  // namespace posetalk
