#pragma once
// Three of the built-in characters (crowd/procedural_characters.h, which describes them), kept
// apart from the other two for length: each returns the finished character.

#include "crowd/character.h"

namespace tessera {

Character makeSpider();
Character makeWinged();
Character makeSerpent();

}  // namespace tessera
