// Security and fault tests that the other server tests do not already make:
// the token comparison, secrets kept out of every log line, the page never
// turning text into HTML, and an event-stream client that stops reading
// (its stream stalls; the vehicle, the API and the other streams do not).

#include "server/agent/log.hpp"
#include "server_fixture.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>
#include <fstream>
#include <regex>
#include <sstream>

namespace sf::server::testing {
namespace {

TEST(Security, TokenComparisonIsRightForEveryLengthAndPosition) {
  const std::string token = "0123456789abcdefXYZ";
  EXPECT_TRUE(constantTimeEquals(token, token));
  EXPECT_FALSE(constantTimeEquals(token, ""));
  EXPECT_FALSE(constantTimeEquals("", token));
  EXPECT_TRUE(constantTimeEquals("", ""));
  for (std::size_t n = 0; n <= token.size() + 1; ++n) {
    const std::string prefix =
        token.substr(0, std::min(n, token.size())) + (n > token.size() ? "!" : "");
    EXPECT_EQ(constantTimeEquals(prefix, token), prefix == token) << n;
  }
  for (std::size_t i = 0; i < token.size(); ++i) {
    std::string t = token;
    t[i] = static_cast<char>(t[i] ^ 0x01);
    EXPECT_FALSE(constantTimeEquals(t, token)) << i;
    t = token;
    t[i] = '\0';  // an embedded NUL is a byte like any other
    EXPECT_FALSE(constantTimeEquals(t, token)) << i;
  }
}

TEST(Security, NoSecretReachesAnyLogLineOrResponse) {
  const std::string token = "tok-3f9a1c77e2b54d10";
  const std::string llm_key = "sk-secret-8d2e4b19c0a7";
  const std::string whisper_key = "wk-secret-55aa0f3e91";
  std::vector<std::string> lines;
  std::mutex m;
  setLogSink([&](const std::string& l) {
    std::lock_guard lock(m);
    lines.push_back(l);
  });
  {
    ServerConfig c = testConfig();
    c.token = token;
    c.llm.api_key = llm_key;
    c.voice.whisper_key = whisper_key;
    TestServer s(c, makeBuiltinProvider());
    httplib::Client anon("127.0.0.1", s.port());
    EXPECT_EQ(anon.Get("/api/v1/state")->status, 401);
    httplib::Client wrong("127.0.0.1", s.port());
    wrong.set_bearer_token_auth(token + "x");
    EXPECT_EQ(wrong.Get("/api/v1/state")->status, 401);
    auto ok = s.get("/api/v1/state");
    EXPECT_EQ(ok.first, 200);
    const std::string state = ok.second.dump();
    EXPECT_EQ(state.find(token), std::string::npos);
    EXPECT_EQ(state.find(llm_key), std::string::npos);
    // The configuration as logged and shown: secrets as "(set)".
    const std::string shown = redacted(c).dump();
    EXPECT_EQ(shown.find(token), std::string::npos);
    EXPECT_EQ(shown.find(llm_key), std::string::npos);
    EXPECT_EQ(shown.find(whisper_key), std::string::npos);
    logConfig(c);  // what `safeflight serve` logs as it starts
    s.post("/api/v1/chat", {{"text", "take off and land"}});
  }
  setLogSink(nullptr);
  // The lines checked are the server's own: its config line, the refused and
  // the answered requests, the mission it started.
  auto logged = [&](const std::string& what) {
    return std::any_of(lines.begin(), lines.end(),
                       [&](const std::string& l) { return l.find(what) != std::string::npos; });
  };
  EXPECT_TRUE(logged("config {"));
  EXPECT_TRUE(logged("GET /api/v1/state 401"));
  EXPECT_TRUE(logged("GET /api/v1/state 200"));
  EXPECT_TRUE(logged("POST /api/v1/chat 200"));
  EXPECT_TRUE(logged("mission m-1 started"));
  for (const auto& l : lines) {
    EXPECT_EQ(l.find(token), std::string::npos) << l;
    EXPECT_EQ(l.find(llm_key), std::string::npos) << l;
    EXPECT_EQ(l.find(whisper_key), std::string::npos) << l;
  }
}

// The page shows user and model text with textContent only: no HTML sink
// anywhere in its scripts (the browser test checks the same in Chromium).
TEST(Security, ThePageHasNoHtmlSinks) {
  const std::regex sink(
      R"(\.innerHTML|\.outerHTML|insertAdjacentHTML|document\.write|\beval\s*\(|new\s+Function\s*\(|srcdoc)");
  int files = 0;
  for (const char* f : {"index.html", "app.js"}) {
    std::ifstream in(kSource + "/web/" + f);
    ASSERT_TRUE(in) << f;
    std::stringstream text;
    text << in.rdbuf();
    ++files;
    std::smatch m;
    const std::string s = text.str();
    EXPECT_FALSE(std::regex_search(s, m, sink)) << f << ": " << m.str();
  }
  EXPECT_EQ(files, 2);
}

/// A client that asks for the event stream and never reads a byte.
class StalledClient {
 public:
  explicit StalledClient(int port) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    const int small = 1024;
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    const std::string req = "GET /api/v1/events HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
    if (connected_)
      connected_ = ::send(fd_, req.data(), req.size(), 0) == static_cast<ssize_t>(req.size());
  }
  ~StalledClient() { ::close(fd_); }
  bool connected() const { return connected_; }

 private:
  int fd_ = -1;
  bool connected_ = false;
};

TEST(Faults, AStalledStreamHoldsItsSlotButNothingElse) {
  ServerConfig c = testConfig();
  c.limits.max_sse_clients = 4;
  TestServer s(c, makeBuiltinProvider());
  std::vector<std::unique_ptr<StalledClient>> stalled;
  for (int i = 0; i < 3; ++i) {
    stalled.push_back(std::make_unique<StalledClient>(s.port()));
    ASSERT_TRUE(stalled.back()->connected());
  }
  ASSERT_TRUE(waitFor([&] { return s.api().sseClients() == 3; }, 5.0));
  // The fourth slot still streams a whole mission, in order.
  EventStream events(s.port());
  ASSERT_TRUE(events.waitConnected());
  const auto [st, body] = s.post("/api/v1/chat", {{"text", "take off to one metre and land"}});
  ASSERT_EQ(st, 200) << body.dump();
  const std::string id = body["mission"]["id"];
  const auto done = events.waitEvent("mission_finished", 300.0, id);
  ASSERT_TRUE(done);
  EXPECT_EQ((*done)["data"]["status"], "succeeded");
  // REST answers meanwhile, and a fifth stream is refused, not queued.
  EXPECT_EQ(s.get("/api/v1/state").first, 200);
  EventStream fifth(s.port());
  ASSERT_TRUE(waitFor([&] { return fifth.finished(); }, 5.0));
  EXPECT_EQ(fifth.status(), 503);
  // Once the stalled clients go away, their slots come back.
  stalled.clear();
  EXPECT_TRUE(waitFor([&] { return s.api().sseClients() <= 1; }, 20.0)) << s.api().sseClients();
}

}  // namespace
}  // namespace sf::server::testing
