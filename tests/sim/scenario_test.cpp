#include "sim/scenario.hpp"

#include <gtest/gtest.h>

TEST(Scenario, Placeholder) { SUCCEED(); }
