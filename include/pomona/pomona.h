// Everything a program that links Pomona::pomona uses: devices, captures, the matcher and the
// tracker (Pomona::core programs need only status.h, context.h and matcher.h).
#pragma once
#include "pomona/camera_info.h"
#include "pomona/capture.h"
#include "pomona/context.h"
#include "pomona/matcher.h"
#include "pomona/status.h"
#include "pomona/tracker.h"
