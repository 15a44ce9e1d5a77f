#include "server/dds/participant.hpp"

#include "server/log/log.hpp"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>

#include <exception>
#include <utility>

namespace amsim::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace {

// The participant's name and domain, read while it still exists.
struct Identity {
  std::string name;
  fdds::DomainId_t domain = 0;
};

Identity identityOf(const fdds::DomainParticipant& participant) {
  return {participant.get_qos().name().to_string(), participant.get_domain_id()};
}

void logFailure(const char* step, const Identity* who, const std::string& what,
                std::string_view topic = {}) noexcept {
  try {
    nlohmann::json fields = {{"step", step}};
    if (who != nullptr) {
      fields["participant"] = who->name;
      fields["domain"] = who->domain;
    }
    if (!topic.empty()) fields["topic"] = std::string(topic);
    fields["code"] = what;
    log::error("dds_teardown_failed", fields);
  } catch (...) {
    // Reporting a failed teardown step is never worth terminating the process.
  }
}

}  // namespace

Participant Participant::create(fdds::DomainId_t domain, const fdds::DomainParticipantQos& qos) {
  return Participant(fdds::DomainParticipantFactory::get_instance()->create_participant(domain, qos));
}

Participant::Participant(Participant&& other) noexcept
    : handle_(std::exchange(other.handle_, nullptr)) {}

Participant& Participant::operator=(Participant&& other) noexcept {
  if (this != &other) {
    close();
    handle_ = std::exchange(other.handle_, nullptr);
  }
  return *this;
}

Participant::~Participant() { close(); }

bool Participant::close() noexcept {
  fdds::DomainParticipant* const participant = std::exchange(handle_, nullptr);
  if (participant == nullptr) return true;
  Identity who;
  try {
    who = identityOf(*participant);
  } catch (...) {
  }
  bool ok = true;
  // Fast DDS checks that every contained entity can be deleted before deleting any (else
  // RETCODE_PRECONDITION_NOT_MET), then deletes the readers and writers, the subscribers
  // and publishers and the topics. Whatever it answers, deleting the participant is still
  // tried: that fails (RETCODE_PRECONDITION_NOT_MET) only if entities remain.
  try {
    const ReturnCode_t code = participant->delete_contained_entities();
    if (code != ReturnCode_t::RETCODE_OK) {
      logFailure("delete_contained_entities", &who, returnCodeName(code));
      ok = false;
    }
  } catch (const std::exception& e) {
    logFailure("delete_contained_entities", &who, std::string("exception: ") + e.what());
    ok = false;
  } catch (...) {
    logFailure("delete_contained_entities", &who, "exception");
    ok = false;
  }
  try {
    const ReturnCode_t code =
        fdds::DomainParticipantFactory::get_instance()->delete_participant(participant);
    if (code != ReturnCode_t::RETCODE_OK) {
      logFailure("delete_participant", &who, returnCodeName(code));
      ok = false;
    }
  } catch (const std::exception& e) {
    logFailure("delete_participant", &who, std::string("exception: ") + e.what());
    ok = false;
  } catch (...) {
    logFailure("delete_participant", &who, "exception");
    ok = false;
  }
  return ok;
}

std::string returnCodeName(const ReturnCode_t& code) {
  switch (code()) {
    case ReturnCode_t::RETCODE_OK: return "RETCODE_OK";
    case ReturnCode_t::RETCODE_ERROR: return "RETCODE_ERROR";
    case ReturnCode_t::RETCODE_UNSUPPORTED: return "RETCODE_UNSUPPORTED";
    case ReturnCode_t::RETCODE_BAD_PARAMETER: return "RETCODE_BAD_PARAMETER";
    case ReturnCode_t::RETCODE_PRECONDITION_NOT_MET: return "RETCODE_PRECONDITION_NOT_MET";
    case ReturnCode_t::RETCODE_OUT_OF_RESOURCES: return "RETCODE_OUT_OF_RESOURCES";
    case ReturnCode_t::RETCODE_NOT_ENABLED: return "RETCODE_NOT_ENABLED";
    case ReturnCode_t::RETCODE_IMMUTABLE_POLICY: return "RETCODE_IMMUTABLE_POLICY";
    case ReturnCode_t::RETCODE_INCONSISTENT_POLICY: return "RETCODE_INCONSISTENT_POLICY";
    case ReturnCode_t::RETCODE_ALREADY_DELETED: return "RETCODE_ALREADY_DELETED";
    case ReturnCode_t::RETCODE_TIMEOUT: return "RETCODE_TIMEOUT";
    case ReturnCode_t::RETCODE_NO_DATA: return "RETCODE_NO_DATA";
    case ReturnCode_t::RETCODE_ILLEGAL_OPERATION: return "RETCODE_ILLEGAL_OPERATION";
    case ReturnCode_t::RETCODE_NOT_ALLOWED_BY_SECURITY: return "RETCODE_NOT_ALLOWED_BY_SECURITY";
  }
  return "RETCODE_" + std::to_string(code());
}

void logTeardownFailure(const char* step, const fdds::DomainParticipant* participant,
                        const ReturnCode_t& code, std::string_view topic) noexcept {
  try {
    if (participant == nullptr) {
      logFailure(step, nullptr, returnCodeName(code), topic);
      return;
    }
    const Identity who = identityOf(*participant);
    logFailure(step, &who, returnCodeName(code), topic);
  } catch (...) {
  }
}

}  // namespace amsim::dds
