#include "semvs/dds/safe_type.h"

#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>

namespace semvs::dds {

bool SupervisorReplyStagesFit(const SerializedPayload_t& payload) {
  // The fields before `stages`, as idl/Supervisor.idl orders them (@final, XCDR1).
  try {
    eprosima::fastcdr::FastBuffer buffer(reinterpret_cast<char*>(payload.data), payload.length);
    eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::DEFAULT_ENDIAN, eprosima::fastcdr::Cdr::DDS_CDR);
    cdr.read_encapsulation();
    msg::ReplyStatus status;
    status.deserialize(cdr);
    bool converged = false;
    uint32_t iterations = 0;
    cdr >> converged >> iterations;
    msg::Pose6 final_error;
    final_error.deserialize(cdr);
    double wall_s = 0;
    uint32_t stages = 0;
    cdr >> wall_s >> stages;
    const size_t used = cdr.getSerializedDataLength();
    return used <= payload.length && stages <= (payload.length - used) / sizeof(uint32_t);
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace semvs::dds
