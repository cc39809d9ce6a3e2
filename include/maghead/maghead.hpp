#pragma once
/// @file maghead.hpp
/// Umbrella header: the whole public API of maghead.
#include "maghead/attitude.hpp"
#include "maghead/axes.hpp"
#include "maghead/budget.hpp"
#include "maghead/calibration.hpp"
#include "maghead/calibration_io.hpp"
#include "maghead/conventions.hpp"
#include "maghead/csv.hpp"
#include "maghead/error.hpp"
#include "maghead/field.hpp"
#include "maghead/geomag.hpp"
#include "maghead/heading.hpp"
#include "maghead/json_input.hpp"
#include "maghead/pipeline.hpp"
#include "maghead/scenario.hpp"
#include "maghead/sensor_model.hpp"
#include "maghead/types.hpp"
