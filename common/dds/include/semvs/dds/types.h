#pragma once
// Maps each IDL type to its generated Fast DDS TypeSupport (PubSubType).
#include "Autofocus.h"
#include "AutofocusPubSubTypes.h"
#include "Calibration.h"
#include "CalibrationPubSubTypes.h"
#include "Common.h"
#include "CommonPubSubTypes.h"
#include "Dfd.h"
#include "DfdPubSubTypes.h"
#include "Image.h"
#include "ImagePubSubTypes.h"
#include "FramePlain.h"
#include "FramePlainPubSubTypes.h"
#include "Imaging.h"
#include "ImagingPubSubTypes.h"
#include "Servo.h"
#include "ServoPubSubTypes.h"
#include "Stage.h"
#include "StagePubSubTypes.h"
#include "Supervisor.h"
#include "SupervisorPubSubTypes.h"
#include "Tracker.h"
#include "TrackerPubSubTypes.h"

#include <fastcdr/exceptions/Exception.h>

namespace semvs::dds {

template <typename T>
struct TypeSupportOf;

// The generated TypeSupport with a malformed sample refused. fastcdr throws
// BadParamException on a bool byte other than 0 or 1 (and its other
// exceptions on other malformed input), and the generated deserialize()
// catches only NotEnoughMemoryException: the exception escaped
// DataReader::take into the service, the change left in the reader's
// history (Fast DDS 2.9's read path does not catch it), so every later
// take would throw again (found by tests/fuzz msg_converters). Fast DDS drops a sample whose deserialize()
// returns false.
template <typename Generated>
class CheckedTypeSupport : public Generated {
 public:
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return Generated::deserialize(payload, data);
    } catch (const eprosima::fastcdr::exception::Exception&) {
      return false;
    }
  }
};

#define SEMVS_DDS_TYPE(T) \
  template <>             \
  struct TypeSupportOf<T> { using type = CheckedTypeSupport<T##PubSubType>; }

SEMVS_DDS_TYPE(semvs::msg::Health);
SEMVS_DDS_TYPE(semvs::msg::Frame);
SEMVS_DDS_TYPE(semvs::msg::FrameS);
SEMVS_DDS_TYPE(semvs::msg::FrameM);
SEMVS_DDS_TYPE(semvs::msg::FrameL);
SEMVS_DDS_TYPE(semvs::msg::ColumnState);
SEMVS_DDS_TYPE(semvs::msg::GrabRequest);
SEMVS_DDS_TYPE(semvs::msg::ColumnCommand);
SEMVS_DDS_TYPE(semvs::msg::ColumnReply);
SEMVS_DDS_TYPE(sensor_msgs::msg::Image);
SEMVS_DDS_TYPE(semvs::msg::StageCommand);
SEMVS_DDS_TYPE(semvs::msg::StageReply);
SEMVS_DDS_TYPE(semvs::msg::StageState);
SEMVS_DDS_TYPE(semvs::msg::StageStop);
SEMVS_DDS_TYPE(semvs::msg::SharpnessEstimate);
SEMVS_DDS_TYPE(semvs::msg::DfdRequest);
SEMVS_DDS_TYPE(semvs::msg::DfdReply);
SEMVS_DDS_TYPE(semvs::msg::DfdModel);
SEMVS_DDS_TYPE(semvs::msg::DepthMap);
SEMVS_DDS_TYPE(semvs::msg::ServoOutput);
SEMVS_DDS_TYPE(semvs::msg::ServoRequest);
SEMVS_DDS_TYPE(semvs::msg::ServoReply);
SEMVS_DDS_TYPE(semvs::msg::ServoDesired);
SEMVS_DDS_TYPE(semvs::msg::AutofocusRequest);
SEMVS_DDS_TYPE(semvs::msg::AutofocusProgress);
SEMVS_DDS_TYPE(semvs::msg::AutofocusReply);
SEMVS_DDS_TYPE(semvs::msg::CalibrationRequest);
SEMVS_DDS_TYPE(semvs::msg::HandEyeResult);
SEMVS_DDS_TYPE(semvs::msg::CalibrationResult);
SEMVS_DDS_TYPE(semvs::msg::CalibrationReply);
SEMVS_DDS_TYPE(semvs::msg::TrackerRequest);
SEMVS_DDS_TYPE(semvs::msg::TrackerReply);
SEMVS_DDS_TYPE(semvs::msg::TrackerState);
SEMVS_DDS_TYPE(semvs::msg::SupervisorRequest);
SEMVS_DDS_TYPE(semvs::msg::SupervisorStatus);
SEMVS_DDS_TYPE(semvs::msg::SupervisorReply);

#undef SEMVS_DDS_TYPE

}  // namespace semvs::dds
