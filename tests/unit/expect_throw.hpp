#pragma once
// EXPECT_THROW_MSG(statement, text): the statement throws an InputError (or a subclass)
// whose message contains `text`.
#include <gtest/gtest.h>

#include <string>

#include "sextant/core/error.hpp"

#define EXPECT_THROW_MSG(statement, text)                                                        \
  do {                                                                                           \
    try {                                                                                        \
      statement;                                                                                 \
      ADD_FAILURE() << #statement " did not throw";                                              \
    } catch (const ::sextant::InputError& e_) {                                                  \
      EXPECT_NE(std::string(e_.what()).find(text), std::string::npos) << e_.what();              \
    }                                                                                            \
  } while (0)
