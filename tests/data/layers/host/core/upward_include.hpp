#pragma once
// A deliberate upward include for the layer rule's test (cmake/tests.cmake): core (layer 0) may
// not use the pipeline (layer 4).
#include "host/pipeline/run_pipeline.hpp"
