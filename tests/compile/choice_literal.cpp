// Compiled by ctest, not linked: a choice compared with a literal that is one of its
// names compiles (choice_literal_compiles); with SEXTANT_TYPO the literal is a typo and
// the file must not compile (choice_typo_does_not_compile, WILL_FAIL).
#include "sextant/core/choice.hpp"

bool is_map(const sextant::Choice<"element", "map">& mode) {
#ifdef SEXTANT_TYPO
  return mode == "mpa";
#else
  return mode == "map";
#endif
}
