// The ikgraph runtime: everything in one include.
#pragma once

#include "ikg/runtime/clip.h"
#include "ikg/runtime/exr.h"
#include "ikg/runtime/forward_kinematics.h"
#include "ikg/runtime/gltf.h"
#include "ikg/runtime/ground.h"
#include "ikg/runtime/math.h"
#include "ikg/runtime/pose.h"
#include "ikg/runtime/result.h"
#include "ikg/runtime/sampling.h"
#include "ikg/runtime/skeleton.h"
#include "ikg/runtime/transform.h"
