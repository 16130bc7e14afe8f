#pragma once
// IDL ↔ core for the dfd adapter: the estimates, the model's optics, the
// height map and the request's sharpness function (idl/Dfd.idl).
#include <string>

#include "Dfd.h"
#include "semvs/common/frame.h"
#include "semvs/common/status.h"
#include "semvs/dfd/depth_map.h"
#include "semvs/dfd/estimator.h"
#include "semvs/dfd/optics.h"

namespace semvs::dfd {

// One frame's estimate as published on rt/semvs/dfd/estimate.
msg::SharpnessEstimate ToMsg(const EstimatorOutput& out, const Frame& frame);

// The learned optics into the model message (DfdModel).
void OpticsToMsg(const LearnedOptics& o, msg::DfdModel* m);

// The height map as published on rt/semvs/dfd/depth_map.
msg::DepthMap ToMsg(const DepthMap& map, const Frame& first, double start_z_um, const std::string& file,
                    const DepthMapOptions& options);

// DfdRequest.function → the core's function; InvalidInput ("unknown
// sharpness function ...") for DFD_FUNCTION_UNSET or a value out of the enum.
Result<SharpnessFunction> FromMsg(msg::DfdFunction f);
msg::DfdFunction ToMsg(SharpnessFunction f);

}  // namespace semvs::dfd
