// Varied English sentences for the synthetic speakers to read: a small
// seeded grammar (statements, questions, exclamations, lists, clauses joined
// by commas) over a few hundred words, so that hours of speech do not repeat
// the same few lines and phrase boundaries fall in different places.
#pragma once

#include <string>

#include "src/core/random.h"

namespace posetalk {

std::string randomSentence(Random& random);

}  // namespace posetalk
