#include "server/dds/endpoints.hpp"
#include "server/dds/dds_error.hpp"

#include <stdexcept>
#include <string>

namespace amsim::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

fdds::Topic* createTopic(fdds::DomainParticipant* participant, fdds::TypeSupport type, const char* topic_name) {
  if (type.register_type(participant) != ReturnCode_t::RETCODE_OK)
    throw entityUnavailable(std::string("a registration of the type ") + type.get_type_name());
  fdds::Topic* topic = participant->create_topic(topic_name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) throw entityUnavailable(std::string("the topic ") + topic_name);
  return topic;
}

fdds::DataWriterQos writerQos(fdds::Publisher* publisher, const char* profile, const fdds::DataWriterQos& builtin) {
  fdds::DataWriterQos from_profile;
  if (publisher->get_datawriter_qos_from_profile(profile, from_profile) == ReturnCode_t::RETCODE_OK) return from_profile;
  return builtin;
}

fdds::DataReaderQos readerQos(fdds::Subscriber* subscriber, const char* profile, const fdds::DataReaderQos& builtin) {
  fdds::DataReaderQos from_profile;
  if (subscriber->get_datareader_qos_from_profile(profile, from_profile) == ReturnCode_t::RETCODE_OK)
    return from_profile;
  return builtin;
}

}  // namespace amsim::dds
