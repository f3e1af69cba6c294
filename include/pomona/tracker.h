// Tracker: live tracking on the robot. Each capture (a folder, a Capture in memory, or its
// clouds) gets persistent fruitlet ids and diameters, kept in a season store (SQLite) that a
// process can reopen; TrackResult says what happened to each mask.
#pragma once
#include "pipeline/track/tracker.h"
