#pragma once
// An include the layer rule allows (cmake/tests.cmake): relocate and texture are both algorithms.
#include "host/core/uvmap.hpp"
#include "host/texture/texture.hpp"
