#pragma once
// LLM providers: what turns a user's words into a skill script. `builtin` is
// the offline interpreter; `openai` talks to any OpenAI-compatible
// chat-completions endpoint. Either way the script a provider returns has
// passed validateScript() for the vehicle state in the context; the executor
// still checks it again before anything moves.

#include "server/agent/config.hpp"
#include "skills/script.hpp"

#include <nlohmann/json.hpp>

#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace sf::server {

/// What a provider needs to know: the world, the vehicle, the limits.
struct ChatContext {
  const skills::WorldInfo* world = nullptr;
  skills::VehicleSnapshot vehicle;
  skills::ScriptLimits limits;
  std::string vehicle_text;  ///< "landed at (0.0, 0.0, 0.0), facing +x", for prompts
};

struct ChatOutcome {
  std::string reply;                      ///< what to tell the user
  std::optional<nlohmann::json> script;   ///< valid for the context, when there is one
  bool stop = false;                      ///< the user asked to stop
  int repairs = 0;                        ///< invalid scripts sent back to the model
  int attempts = 0;                       ///< HTTP requests made (openai)
  std::vector<skills::Problem> problems;  ///< of the last script when none was valid
};

/// The provider could not answer: endpoint down, timeout, HTTP error, an
/// unusable reply. The message is for the user and holds no secret.
class ProviderError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Provider {
 public:
  virtual ~Provider() = default;
  virtual std::string name() const = 0;
  /// Throws ProviderError when it cannot answer at all.
  virtual ChatOutcome chat(const std::string& text, const ChatContext& context) = 0;
};

std::unique_ptr<Provider> makeBuiltinProvider();
/// Loads the prompts (throws ConfigError naming the file when they are missing
/// or malformed).
std::unique_ptr<Provider> makeOpenAiProvider(const LlmConfig& config);
std::unique_ptr<Provider> makeProvider(const LlmConfig& config);

// The pieces of the openai provider, exposed for tests.

struct Prompts {
  std::string system_template;  ///< prompts/system.md, with {{placeholders}}
  nlohmann::json examples;      ///< prompts/examples.json: [{user, script | reply}]
};
Prompts loadPrompts(const std::string& dir);
/// The system prompt with {{skills}}, {{landmarks}}, {{geofence}}, {{vehicle}}
/// and {{limits}} filled in from the context.
std::string renderSystemPrompt(const Prompts& prompts, const ChatContext& context);

/// What the model answered, read from a chat-completions response.
struct ModelAnswer {
  std::string text;  ///< the message's content
  std::optional<std::string> tool_call_id;
  std::optional<std::string> tool_name;  ///< run_script or stop_mission
  std::optional<std::string> arguments;  ///< the raw JSON text of the call's arguments
  nlohmann::json message;                ///< the assistant message, to send back in a repair
};
/// Throws ProviderError when the response is not a chat completion.
ModelAnswer parseCompletion(const std::string& body);

}  // namespace sf::server
