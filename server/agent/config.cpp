#include "server/agent/config.hpp"

#include "server/agent/log.hpp"

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

namespace sf::server {

using nlohmann::json;

namespace {

// Reads the keys of one JSON object into fields, strictly: each key is known,
// each value of the right type and range.
class Reader {
 public:
  Reader(const json& obj, std::string source, std::string pointer = "")
      : obj_(obj), source_(std::move(source)), pointer_(std::move(pointer)) {
    if (!obj_.is_object()) fail("", "must be an object");
  }

  void str(const char* key, std::string& out, const std::vector<std::string>& choices = {}) {
    const json* v = take(key);
    if (!v) return;
    if (!v->is_string()) fail(key, "must be a string");
    const std::string s = v->get<std::string>();
    if (!choices.empty() && std::find(choices.begin(), choices.end(), s) == choices.end()) {
      std::string list;
      for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
      fail(key, "must be one of " + list + " (got \"" + s + "\")");
    }
    out = s;
  }

  template <class T>
  void num(const char* key, T& out, double lo, double hi) {
    const json* v = take(key);
    if (!v) return;
    if (!v->is_number()) fail(key, "must be a number");
    const double d = v->get<double>();
    if (std::is_integral_v<T> && d != static_cast<double>(static_cast<long long>(d)))
      fail(key, "must be a whole number");
    if (!(d >= lo && d <= hi)) {
      std::ostringstream m;
      m << "must be in [" << lo << ", " << hi << "] (got " << d << ")";
      fail(key, m.str());
    }
    out = static_cast<T>(d);
  }

  /// A non-empty array of numbers, each in [lo, hi].
  void nums(const char* key, std::vector<double>& out, double lo, double hi) {
    const json* v = take(key);
    if (!v) return;
    if (!v->is_array() || v->empty()) fail(key, "must be a non-empty array of numbers");
    std::vector<double> got;
    for (const auto& e : *v) {
      if (!e.is_number()) fail(key, "must be a non-empty array of numbers");
      const double d = e.get<double>();
      if (!(d >= lo && d <= hi)) {
        std::ostringstream m;
        m << "values must be in [" << lo << ", " << hi << "] (got " << d << ")";
        fail(key, m.str());
      }
      got.push_back(d);
    }
    out = std::move(got);
  }

  const json* object(const char* key) { return take(key); }

  /// Every key not read is unknown: a typo the user should hear about.
  void finish() const {
    for (const auto& [k, v] : obj_.items())
      if (!seen_.count(k)) fail(k, "is not a known setting (see docs/server.md)");
  }

  [[noreturn]] void fail(const std::string& key, const std::string& what) const {
    const std::string at = pointer_ + (key.empty() ? "" : "/" + key);
    throw ConfigError(source_ + ": " + (at.empty() ? "" : at + " ") + what);
  }

  Reader nested(const json& obj, const char* key) const {
    return Reader(obj, source_, pointer_ + "/" + key);
  }

 private:
  const json* take(const char* key) {
    seen_.insert(key);
    auto it = obj_.find(key);
    return it == obj_.end() || it->is_null() ? nullptr : &*it;
  }
  const json& obj_;
  std::string source_, pointer_;
  std::set<std::string> seen_;
};

}  // namespace

void applyConfigJson(ServerConfig& c, const json& j, const std::string& source) {
  Reader r(j, source);
  r.str("host", c.host);
  r.num("port", c.port, 1, 65535);
  r.str("token", c.token);
  r.str("scenario", c.scenario);
  r.num("seed", c.seed, 0, 9.007199254740992e15);
  r.num("sim_speed", c.sim_speed, 0.1, 20.0);
  r.str("data_dir", c.data_dir);
  r.str("estop_action", c.estop_action, {"hold", "land"});
  r.str("server_loss_action", c.server_loss_action, {"hold", "land"});
  r.str("web_dir", c.web_dir);
  if (const json* l = r.object("llm")) {
    Reader q = r.nested(*l, "llm");
    LlmConfig& m = c.llm;
    q.str("provider", m.provider, {"builtin", "openai"});
    q.str("base_url", m.base_url);
    q.str("model", m.model);
    q.str("api_key", m.api_key);
    q.str("mode", m.mode, {"tools", "json"});
    q.num("timeout_s", m.timeout_s, 0.05, 600.0);
    q.num("connect_timeout_s", m.connect_timeout_s, 0.05, 60.0);
    q.num("retries", m.retries, 0, 10);
    q.num("backoff_s", m.backoff_s, 0.0, 60.0);
    q.num("max_repairs", m.max_repairs, 0, 10);
    q.num("temperature", m.temperature, 0.0, 2.0);
    q.str("prompts_dir", m.prompts_dir);
    q.finish();
  }
  if (const json* l = r.object("voice")) {
    Reader q = r.nested(*l, "voice");
    VoiceConfig& m = c.voice;
    q.str("transcriber", m.transcriber, {"pocketsphinx", "whisper", "none"});
    q.str("whisper_url", m.whisper_url);
    q.str("whisper_api", m.whisper_api, {"openai", "whisper.cpp"});
    q.str("whisper_model", m.whisper_model);
    q.str("whisper_key", m.whisper_key);
    q.num("timeout_s", m.timeout_s, 0.05, 600.0);
    q.str("model_dir", m.model_dir);
    q.str("dictionary", m.dictionary);
    q.str("pocketsphinx_options", m.pocketsphinx_options);
    q.nums("vtln_warps", m.vtln_warps, 0.7, 1.5);
    q.num("max_audio_s", m.max_audio_s, 1.0, 600.0);
    q.num("max_audio_bytes", m.max_audio_bytes, 1024, 256.0 * 1024 * 1024);
    q.num("confirm_below", m.confirm_below, 0.0, 1.0);
    q.num("confirm_below_snr_db", m.confirm_below_snr_db, -100.0, 100.0);
    q.num("sound_alike_edits", m.sound_alike_edits, 0.0, 1.0);
    q.num("alternative_margin", m.alternative_margin, -1000.0, 1000.0);
    q.num("clause_margin", m.clause_margin, -1000.0, 1000.0);
    q.num("confirm_timeout_s", m.confirm_timeout_s, 0.01, 3600.0);
    q.finish();
  }
  if (const json* l = r.object("limits")) {
    Reader q = r.nested(*l, "limits");
    LimitsConfig& m = c.limits;
    q.num("max_body_bytes", m.max_body_bytes, 1024, 64.0 * 1024 * 1024);
    q.num("max_sse_clients", m.max_sse_clients, 1, 1000);
    q.num("max_text_chars", m.max_text_chars, 1, 100000);
    q.num("max_missions_kept", m.max_missions_kept, 1, 100000);
    q.num("max_script_steps", m.script.max_steps, 1, 10000);
    q.num("max_repeat", m.script.max_repeat, 1, 1000);
    q.num("max_depth", m.script.max_depth, 1, 10);
    q.num("max_script_duration_s", m.script.max_duration_s, 1.0, 86400.0);
    q.num("max_script_bytes", m.script.max_bytes, 256, 16.0 * 1024 * 1024);
    q.finish();
  }
  if (const json* l = r.object("safety")) {
    try {
      skills::applySafetyJson(c.safety, *l);
    } catch (const std::invalid_argument& e) {
      throw ConfigError(source + ": /safety" + e.what());
    }
  }
  r.finish();
}

void applyConfigFile(ServerConfig& c, const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot read the config file");
  std::ostringstream s;
  s << in.rdbuf();
  json j;
  try {
    j = json::parse(s.str());
  } catch (const json::exception& e) {
    throw ConfigError(path + ": not valid JSON: " + e.what());
  }
  applyConfigJson(c, j, path);
}

void applyEnvironment(ServerConfig& c, const GetEnv& getenv) {
  json j = json::object();
  json llm = json::object();
  auto text = [&](const char* var, json& into, const char* key) {
    if (const char* v = getenv(var); v && *v) into[key] = v;
  };
  auto number = [&](const char* var, json& into, const char* key) {
    const char* v = getenv(var);
    if (!v || !*v) return;
    try {
      std::size_t used = 0;
      const double d = std::stod(v, &used);
      if (used != std::string(v).size()) throw std::invalid_argument(v);
      into[key] = d;
    } catch (const std::exception&) {
      throw ConfigError(std::string("$") + var + ": must be a number (got \"" + v + "\")");
    }
  };
  text("SAFEFLIGHT_HOST", j, "host");
  number("SAFEFLIGHT_PORT", j, "port");
  text("SAFEFLIGHT_TOKEN", j, "token");
  text("SAFEFLIGHT_SCENARIO", j, "scenario");
  text("SAFEFLIGHT_DATA_DIR", j, "data_dir");
  text("SAFEFLIGHT_LLM_PROVIDER", llm, "provider");
  text("SAFEFLIGHT_LLM_BASE_URL", llm, "base_url");
  text("SAFEFLIGHT_LLM_MODEL", llm, "model");
  text("SAFEFLIGHT_LLM_API_KEY", llm, "api_key");
  if (!llm.empty()) j["llm"] = llm;
  json voice = json::object();
  text("SAFEFLIGHT_TRANSCRIBER", voice, "transcriber");
  text("SAFEFLIGHT_WHISPER_URL", voice, "whisper_url");
  text("SAFEFLIGHT_WHISPER_API_KEY", voice, "whisper_key");
  if (!voice.empty()) j["voice"] = voice;
  applyConfigJson(c, j, "environment");
  if (c.llm.api_key.empty())
    if (const char* v = getenv("OPENAI_API_KEY"); v && *v) c.llm.api_key = v;
}

bool isLoopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

std::string check(const ServerConfig& c) {
  if (!isLoopback(c.host) && c.token.empty())
    return "listening on " + c.host +
           " (beyond loopback) needs a bearer token: set \"token\" in the config file or "
           "$SAFEFLIGHT_TOKEN";
  if (!c.token.empty() && c.token.size() < 16)
    return "the bearer token is too short: use at least 16 characters";
  if (c.llm.provider == "openai") {
    if (c.llm.base_url.empty())
      return "the openai provider needs llm.base_url (or $SAFEFLIGHT_LLM_BASE_URL), e.g. "
             "https://api.openai.com/v1";
    if (c.llm.base_url.rfind("http://", 0) != 0 && c.llm.base_url.rfind("https://", 0) != 0)
      return "llm.base_url must start with http:// or https:// (got \"" + c.llm.base_url + "\")";
    if (c.llm.model.empty())
      return "the openai provider needs llm.model (or $SAFEFLIGHT_LLM_MODEL)";
  }
  if (c.voice.transcriber == "whisper") {
    if (c.voice.whisper_url.rfind("http://", 0) != 0 &&
        c.voice.whisper_url.rfind("https://", 0) != 0)
      return "the whisper transcriber needs voice.whisper_url (or $SAFEFLIGHT_WHISPER_URL), "
             "http:// or https://";
  }
  return {};
}

json redacted(const ServerConfig& c) {
  auto secret = [](const std::string& s) { return s.empty() ? "(none)" : "(set)"; };
  return {{"host", c.host},
          {"port", c.port},
          {"token", secret(c.token)},
          {"scenario", c.scenario},
          {"seed", c.seed},
          {"sim_speed", c.sim_speed},
          {"data_dir", c.data_dir},
          {"estop_action", c.estop_action},
          {"server_loss_action", c.server_loss_action},
          {"web_dir", c.web_dir},
          {"llm",
           {{"provider", c.llm.provider},
            {"base_url", c.llm.base_url},
            {"model", c.llm.model},
            {"api_key", secret(c.llm.api_key)},
            {"mode", c.llm.mode},
            {"timeout_s", c.llm.timeout_s},
            {"retries", c.llm.retries},
            {"max_repairs", c.llm.max_repairs}}},
          {"voice",
           {{"transcriber", c.voice.transcriber},
            {"whisper_url", c.voice.whisper_url},
            {"whisper_api", c.voice.whisper_api},
            {"whisper_key", secret(c.voice.whisper_key)},
            {"max_audio_s", c.voice.max_audio_s},
            {"max_audio_bytes", c.voice.max_audio_bytes},
            {"confirm_below", c.voice.confirm_below},
            {"confirm_below_snr_db", c.voice.confirm_below_snr_db},
            {"alternative_margin", c.voice.alternative_margin},
            {"clause_margin", c.voice.clause_margin},
            {"confirm_timeout_s", c.voice.confirm_timeout_s}}},
          {"limits",
           {{"max_body_bytes", c.limits.max_body_bytes},
            {"max_sse_clients", c.limits.max_sse_clients},
            {"max_text_chars", c.limits.max_text_chars},
            {"max_script_steps", c.limits.script.max_steps},
            {"max_script_bytes", c.limits.script.max_bytes},
            {"max_script_duration_s", c.limits.script.max_duration_s}}},
          {"safety", skills::safetyJson(c.safety)}};
}

void logConfig(const ServerConfig& c) {
  log("config " + redacted(c).dump());
}

}  // namespace sf::server
