#pragma once
// The server's configuration: defaults, then a JSON file, then the
// environment, then command-line flags, each overriding the one before
// (docs/server.md lists every key). check() refuses what must not run: a
// listener beyond loopback without a bearer token, an LLM provider without its
// endpoint.

#include "skills/safety.hpp"
#include "skills/script.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>

namespace sf::server {

struct LlmConfig {
  std::string provider = "builtin";  ///< builtin | openai
  std::string base_url;  ///< e.g. https://api.openai.com/v1 (…/chat/completions is appended)
  std::string model;
  std::string api_key;  ///< never logged; also from $SAFEFLIGHT_LLM_API_KEY or $OPENAI_API_KEY
  std::string mode = "tools";  ///< tools (one run_script tool) | json (JSON object output)
  double timeout_s = 30.0;     ///< per attempt, whole request
  double connect_timeout_s = 5.0;
  int retries = 2;         ///< further attempts after a timeout, a connection error, 429 or 5xx
  double backoff_s = 0.5;  ///< wait before retry k: backoff_s * 2^k
  int max_repairs = 2;     ///< invalid scripts sent back with their problems at most this often
  double temperature = 0.0;
  std::string prompts_dir = "prompts";
};

/// Speech to text for POST /api/v1/voice (docs/voice.md).
struct VoiceConfig {
  std::string transcriber = "pocketsphinx";  ///< pocketsphinx | whisper | none
  std::string whisper_url;                   ///< e.g. http://127.0.0.1:9000/v1 or http://host:8080
  std::string whisper_api =
      "openai";  ///< openai (/audio/transcriptions) | whisper.cpp (/inference)
  std::string whisper_model = "whisper-1";
  std::string whisper_key;  ///< never logged; also $SAFEFLIGHT_WHISPER_API_KEY
  double timeout_s = 30.0;
  std::string model_dir = "/usr/share/pocketsphinx/model/en-us/en-us";
  std::string dictionary = "/usr/share/pocketsphinx/model/en-us/cmudict-en-us.dict";
  /// Wider beams than pocketsphinx's defaults (a small grammar is cheap to
  /// search, and narrow beams lose whole commands), no noise removal (it eats
  /// quiet words), a lower word insertion probability (fewer made-up words).
  /// The decoders add -compallsen: every senone scored, once per utterance (docs/voice.md).
  std::string pocketsphinx_options =
      "-beam 1e-60 -wbeam 1e-50 -pbeam 1e-60 -remove_noise no -wip 0.1";
  /// Frequency warps (vocal tract length) the grammar is decoded with; the
  /// one whose sentence fits the audio best is taken (docs/voice.md).
  std::vector<double> vtln_warps = {1.0};
  /// Words of the grammar within this many phone edits per phone of each
  /// other are close alternatives, decoded again in each other's place.
  double sound_alike_edits = 0.5;
  /// A motion whose close alternative (another motion) fits the audio within
  /// this margin is asked about (docs/voice.md).
  double alternative_margin = 15.0;
  /// ... and a whole clause of another kind heard in its place ("return
  /// home" heard as "wait and go home"), within this one: a rival of another
  /// kind is asked about only nearer than one word in another's place.
  double clause_margin = 12.0;
  double max_audio_s = 30.0;
  std::size_t max_audio_bytes = 8u << 20;
  /// A motion heard with less confidence than this (when the transcriber
  /// gives one) is asked about before it flies.
  double confirm_below = 0.5;
  /// A motion heard in audio whose speech is less than this many dB over the
  /// noise under it (Audio::snr_db) is asked about: in noise, the
  /// recognizer's mishearings fit the audio as well as the right words (at
  /// 20 dB of white noise, measured 18-21 dB, 19 of 720 flew wrong at 15).
  double confirm_below_snr_db = 25.0;
  double confirm_timeout_s = 20.0;  ///< a pending confirmation expires after this
};

struct LimitsConfig {
  std::size_t max_body_bytes = 256 * 1024;  ///< larger request bodies get 413
  int max_sse_clients = 16;                 ///< more get 503 too_many_clients
  std::size_t max_text_chars = 2000;        ///< a chat request's text
  int max_missions_kept = 200;              ///< history in memory
  skills::ScriptLimits script;
};

struct ServerConfig {
  std::string host = "127.0.0.1";
  int port = 8080;
  std::string token;  ///< bearer token; required when host is not loopback
  std::string scenario = "scenarios/corridor.json";
  std::uint64_t seed = 1;
  double sim_speed = 1.0;  ///< simulated seconds per wall-clock second
  /// The SQLite store (safeflight.db: missions, events, the vehicle's last
  /// state) and a JSON file per finished mission; nothing kept when empty.
  std::string data_dir;
  std::string estop_action = "hold";  ///< hold | land
  /// What the vehicle did when the server went away mid-flight (a flight
  /// controller's offboard-loss failsafe): on restart it is found hovering
  /// where it was last seen (hold) or landed below it (land).
  std::string server_loss_action = "hold";
  std::string web_dir = "web";  ///< the page served at / (none when empty)
  LlmConfig llm;
  VoiceConfig voice;
  LimitsConfig limits;
  skills::SafetyParams safety;  ///< the failsafes (docs/safety.md)
};

/// A configuration that cannot be used: where (file and key) and why.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Applies a JSON config file's keys over `config`. Unknown keys, wrong types
/// and out-of-range values are errors that name the file and the key.
void applyConfigFile(ServerConfig& config, const std::string& path);
void applyConfigJson(ServerConfig& config, const nlohmann::json& j, const std::string& source);

/// Applies SAFEFLIGHT_* variables (and OPENAI_API_KEY when no key is set).
using GetEnv = std::function<const char*(const char*)>;
void applyEnvironment(ServerConfig& config, const GetEnv& getenv);

/// Empty when the configuration can run, else why not.
std::string check(const ServerConfig& config);

/// 127.0.0.1, ::1, localhost and the rest of 127.0.0.0/8.
bool isLoopback(const std::string& host);

/// The configuration for logs and /state: secrets replaced by "(set)".
nlohmann::json redacted(const ServerConfig& config);
/// Logs the configuration as `serve` starts with it: "config {...}", redacted.
void logConfig(const ServerConfig& config);

}  // namespace sf::server
