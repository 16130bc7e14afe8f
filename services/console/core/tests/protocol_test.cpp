// The foxglove.websocket.v1 logic without sockets: what a client sends, what
// the session becomes, what the server answers.
#include "semvs/console/protocol.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "semvs/console/delivery.h"

namespace semvs::console {
namespace {

using nlohmann::json;

std::vector<Channel> Channels() {
  return {{1, "/semvs/stage/state", "json", "semvs.msg.StageState", "{}", false},
          {5, "/semvs/imaging/frame", "json", "foxglove.RawImage", "{}", true}};
}
std::vector<Service> Services() { return {{1, "/semvs/supervisor", "semvs.msg.SupervisorRequest", "{}", "{}", true}}; }

json Only(const Reaction& r) {
  EXPECT_EQ(r.text.size(), 1u);
  return r.text.empty() ? json() : json::parse(r.text[0]);
}

std::string CallBytes(uint32_t service, uint32_t call, const std::string& enc, const std::string& payload) {
  std::string b(1, '\x02');
  for (uint32_t v : {service, call, static_cast<uint32_t>(enc.size())})
    for (int i = 0; i < 4; ++i) b.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
  return b + enc + payload;
}

TEST(Protocol, SubscribeThenUnsubscribe) {
  Session s;
  auto r = HandleText(s, R"({"op":"subscribe","subscriptions":[{"id":7,"channelId":5}]})", Channels(), Limits());
  EXPECT_TRUE(r.text.empty());
  ASSERT_EQ(r.subscribed_channels, std::vector<uint32_t>{5});
  EXPECT_EQ(s.sub_of_channel.at(5), 7u);
  r = HandleText(s, R"({"op":"unsubscribe","subscriptionIds":[7]})", Channels(), Limits());
  EXPECT_EQ(r.unsubscribed_channels, std::vector<uint32_t>{5});
  EXPECT_TRUE(s.channel_of_sub.empty());
}

TEST(Protocol, MalformedJsonIsRefusedWithAStatusError) {
  Session s;
  const json j = Only(HandleText(s, "{\"op\": \"subscribe\", ", Channels(), Limits()));
  EXPECT_EQ(j["op"], "status");
  EXPECT_EQ(j["level"], 2);
  EXPECT_NE(j["message"].get<std::string>().find("malformed JSON"), std::string::npos);
}

TEST(Protocol, UnknownChannelAndReusedIdsAreRefused) {
  Session s;
  Reaction r = HandleText(s, R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":99}]})", Channels(), Limits());
  EXPECT_EQ(r.errors, 1);
  EXPECT_NE(Only(r)["message"].get<std::string>().find("unknown channel 99"), std::string::npos);
  EXPECT_TRUE(s.channel_of_sub.empty());
  HandleText(s, R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":1}]})", Channels(), Limits());
  r = HandleText(s, R"({"op":"subscribe","subscriptions":[{"id":1,"channelId":5}]})", Channels(), Limits());
  EXPECT_NE(Only(r)["message"].get<std::string>().find("in use"), std::string::npos);
  r = HandleText(s, R"({"op":"subscribe","subscriptions":[{"id":-3,"channelId":"x"}]})", Channels(), Limits());
  EXPECT_EQ(r.errors, 1);
}

TEST(Protocol, OversizedMessagesAreRefused) {
  Session s;
  Limits l;
  l.max_message_bytes = 100;
  const std::string big = R"({"op":"subscribe","subscriptions":[)" + std::string(200, ' ') + "]}";
  EXPECT_NE(Only(HandleText(s, big, Channels(), l))["message"].get<std::string>().find("exceeds"), std::string::npos);
  EXPECT_EQ(HandleBinary(s, std::string(101, '\x02'), Services(), l).errors, 1);
}

TEST(Protocol, UnknownOpAndNonObjectAreRefused) {
  Session s;
  EXPECT_EQ(HandleText(s, R"({"op":"setParameters"})", Channels(), Limits()).errors, 1);
  EXPECT_EQ(HandleText(s, "[1,2]", Channels(), Limits()).errors, 1);
  EXPECT_EQ(HandleText(s, "", Channels(), Limits()).errors, 1);
}

TEST(Protocol, ServiceCallNeedsTheToken) {
  Session viewer;
  Reaction r = HandleBinary(viewer, CallBytes(1, 42, "json", R"({"kind":"SUP_ABORT"})"), Services(), Limits());
  EXPECT_FALSE(r.call);
  ASSERT_EQ(r.text.size(), 2u);
  const json failure = json::parse(r.text[1]);
  EXPECT_EQ(failure["op"], "serviceCallFailure");
  EXPECT_EQ(failure["callId"], 42);
  EXPECT_NE(failure["message"].get<std::string>().find("access token"), std::string::npos);

  Session commander;
  commander.may_command = true;
  r = HandleBinary(commander, CallBytes(1, 43, "json", R"({"kind":"SUP_ABORT"})"), Services(), Limits());
  ASSERT_TRUE(r.call);
  EXPECT_EQ(r.call->call_id, 43u);
  EXPECT_EQ(r.call->payload, R"({"kind":"SUP_ABORT"})");
}

TEST(Protocol, TruncatedOrUnknownBinaryIsRefused) {
  Session s;
  s.may_command = true;
  EXPECT_EQ(HandleBinary(s, std::string("\x02\x01", 2), Services(), Limits()).errors, 1);
  EXPECT_EQ(HandleBinary(s, std::string("\x09", 1), Services(), Limits()).errors, 1);
  std::string bad_len = CallBytes(1, 1, "json", "{}");
  bad_len[9] = '\x7f';  // encoding length past the end
  EXPECT_EQ(HandleBinary(s, bad_len, Services(), Limits()).errors, 1);
  EXPECT_EQ(HandleBinary(s, CallBytes(9, 1, "json", "{}"), Services(), Limits()).errors, 1);
  EXPECT_EQ(HandleBinary(s, CallBytes(1, 1, "cbor", "{}"), Services(), Limits()).errors, 1);
}

TEST(Protocol, MessageDataFrameLayout) {
  const std::string f = MessageDataFrame(0x01020304, 0x1122334455667788ull, "hi");
  ASSERT_EQ(f.size(), 15u);
  EXPECT_EQ(f[0], '\x01');
  EXPECT_EQ(f[1], '\x04');  // little-endian
  EXPECT_EQ(f[5], '\x88');
  EXPECT_EQ(f.substr(13), "hi");
  const std::string r = ServiceResponseFrame(2, 3, "json", "{}");
  EXPECT_EQ(r[0], '\x03');
  EXPECT_EQ(r.substr(13, 4), "json");
  EXPECT_EQ(r.substr(17), "{}");
}

TEST(Protocol, AdvertiseListsChannelsWithSchemas) {
  const json a = json::parse(AdvertiseJson(Channels()));
  EXPECT_EQ(a["op"], "advertise");
  ASSERT_EQ(a["channels"].size(), 2u);
  EXPECT_EQ(a["channels"][0]["topic"], "/semvs/stage/state");
  EXPECT_EQ(a["channels"][0]["schemaEncoding"], "jsonschema");
  const json info = json::parse(ServerInfoJson("x", "1", false));
  EXPECT_EQ(info["capabilities"], json::array({"services"}));
  EXPECT_EQ(info["metadata"]["access"], "view");
}

TEST(Protocol, QueryParamAndToken) {
  EXPECT_EQ(QueryParam("/?token=abc&x=1", "token"), "abc");
  EXPECT_EQ(QueryParam("/?x=1&token=a%62c", "token"), "abc");
  EXPECT_EQ(QueryParam("/?x=1", "token"), "");
  EXPECT_EQ(QueryParam("/?token=%zz", "token"), "%zz");
  EXPECT_TRUE(TokenEquals("abc", "abc"));
  EXPECT_FALSE(TokenEquals("abc", "abd"));
  EXPECT_FALSE(TokenEquals("", "abc"));
  const std::string t = NewToken();
  EXPECT_EQ(t.size(), 32u);
  EXPECT_NE(t, NewToken());
}

TEST(Delivery, MessagesWaitAsTheLatestWhileTheClientsQueueIsFull) {
  DeliveryLimits l;
  l.frame_queue_bytes = 5000;
  l.small_queue_bytes = 2000;
  EXPECT_EQ(Decide(true, 0, l), Delivery::kSend);
  EXPECT_EQ(Decide(true, 5000, l), Delivery::kSend);
  EXPECT_EQ(Decide(true, 5001, l), Delivery::kHoldLatest);
  EXPECT_EQ(Decide(false, 2000, l), Delivery::kSend);
  EXPECT_EQ(Decide(false, 2001, l), Delivery::kHoldLatest);
  std::string why;
  EXPECT_TRUE(l.IsValid(&why)) << why;
  l.small_queue_bytes = 10;
  EXPECT_FALSE(l.IsValid(&why));
}

}  // namespace
}  // namespace semvs::console
