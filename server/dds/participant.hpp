// Ownership and teardown of a Fast DDS DomainParticipant, shared by the bridge and
// `amsim dds-echo`: deleting the owner deletes every entity the participant contains
// (writers, readers, publishers, subscribers, topics), then the participant itself.
#pragma once

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastrtps/types/TypesBase.h>

#include <string>
#include <string_view>

namespace amsim::dds {

// Owns one DomainParticipant (or nothing). Move-only.
class Participant {
 public:
  Participant() = default;
  // Takes ownership of `handle` (may be null).
  explicit Participant(eprosima::fastdds::dds::DomainParticipant* handle) noexcept : handle_(handle) {}
  // Creates a participant on `domain`; the result is empty when Fast DDS cannot create it,
  // so that each caller reports the failure in its own words.
  static Participant create(eprosima::fastdds::dds::DomainId_t domain,
                            const eprosima::fastdds::dds::DomainParticipantQos& qos);

  Participant(Participant&& other) noexcept;
  Participant& operator=(Participant&& other) noexcept;
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  // close(); never throws.
  ~Participant();

  eprosima::fastdds::dds::DomainParticipant* get() const noexcept { return handle_; }
  eprosima::fastdds::dds::DomainParticipant* operator->() const noexcept { return handle_; }
  explicit operator bool() const noexcept { return handle_ != nullptr; }

  // Deletes the participant's contained entities, then the participant. Every Fast DDS
  // return code is checked; a failing step is logged (event "dds_teardown_failed", at error
  // level, with the step, the participant's name and domain, and the return code) and the
  // remaining steps still run. Returns true if every step succeeded (or nothing was owned).
  // Afterwards the owner is empty whatever the outcome: a participant Fast DDS refused to
  // delete is not retried (the factory releases it when the process exits).
  bool close() noexcept;

 private:
  eprosima::fastdds::dds::DomainParticipant* handle_ = nullptr;
};

// "RETCODE_OK", "RETCODE_PRECONDITION_NOT_MET", ... ("RETCODE_<n>" for an unknown value).
std::string returnCodeName(const eprosima::fastrtps::types::ReturnCode_t& code);

// Logs the "dds_teardown_failed" event for a step of tearing down `participant`'s entities
// that Fast DDS refused (`participant` null: unknown; `topic`, if given, names the writer's
// or reader's topic). Never throws.
void logTeardownFailure(const char* step, const eprosima::fastdds::dds::DomainParticipant* participant,
                        const eprosima::fastrtps::types::ReturnCode_t& code,
                        std::string_view topic = {}) noexcept;

}  // namespace amsim::dds
