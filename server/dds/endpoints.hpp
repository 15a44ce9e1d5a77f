// Topic and endpoint-QoS creation, written once for the bridge, `amsim dds-echo` and the
// DDS end of `amsim controller`: the type is registered and the topic created with every
// return code checked, and an endpoint's QoS is its XML profile when one was loaded (by the
// names in topics.hpp), the built-in QoS (qos.hpp) otherwise.
#pragma once

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

namespace amsim::dds {

// Registers `type` with `participant` and creates the topic `topic_name` of it (default
// topic QoS). Throws dds::entityUnavailable (an amsim::Error) naming the type or topic Fast DDS refused. The
// participant owns the topic (Participant::close deletes it).
eprosima::fastdds::dds::Topic* createTopic(eprosima::fastdds::dds::DomainParticipant* participant,
                                           eprosima::fastdds::dds::TypeSupport type, const char* topic_name);

// The XML data_writer / data_reader profile `profile` if one was loaded, else `builtin`.
eprosima::fastdds::dds::DataWriterQos writerQos(eprosima::fastdds::dds::Publisher* publisher, const char* profile,
                                                const eprosima::fastdds::dds::DataWriterQos& builtin);
eprosima::fastdds::dds::DataReaderQos readerQos(eprosima::fastdds::dds::Subscriber* subscriber, const char* profile,
                                                const eprosima::fastdds::dds::DataReaderQos& builtin);

}  // namespace amsim::dds
