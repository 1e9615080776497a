#pragma once
// Speech to text for POST /api/v1/voice. `pocketsphinx` (offline, the default)
// decodes with a grammar generated from the skill vocabulary, numbers and the
// world's landmarks, i.e. the phrasings the builtin interpreter reads
// (docs/voice.md); `whisper` posts the audio to an OpenAI-compatible
// /v1/audio/transcriptions or to whisper.cpp's /inference.

#include "server/agent/audio.hpp"
#include "server/agent/config.hpp"
#include "skills/skill_library.hpp"

#include <functional>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

namespace sf::server {

/// The transcriber could not work (service down, model missing): 503.
class TranscriberError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A sentence the audio could also have been: one word of what was heard
/// replaced by one that sounds like it.
struct Alternative {
  std::string text;
  /// How much better the heard sentence fits the audio than this one: the
  /// difference of their acoustic log-likelihoods (pocketsphinx's score units)
  /// per frame of the replaced word. Near 0 or below: as likely as the heard one.
  double margin = 0.0;
  std::string in_doubt;  ///< the heard word it replaces or leaves out
  bool sentence = true;  ///< whether it is a sentence of the grammar ("go to the four" is not)
};

/// What was heard, and how sure the transcriber is of it.
struct Transcript {
  std::string text;          ///< the words heard (lower case); empty when nothing was
  double confidence = -1.0;  ///< 0..1 (the transcriber's posterior); -1 when it gives none
  std::vector<Alternative> alternatives;  ///< the close ones, least margin first
  /// The audio's speech over its noise (Audio::snr_db), as the caller measured it.
  double snr_db = std::numeric_limits<double>::infinity();
};

/// Whether an alternative to the heard text would mean something else (a
/// different motion): only those are worth the transcriber's time.
using AlternativeFilter =
    std::function<bool(const std::string& heard, const std::string& alternative)>;

class Transcriber {
 public:
  virtual ~Transcriber() = default;
  virtual std::string name() const = 0;
  /// The words heard (lower case); empty when nothing was understood.
  virtual std::string transcribe(const Audio& audio) { return hear(audio).text; }
  /// The words heard with the transcriber's confidence.
  virtual Transcript hear(const Audio& audio) = 0;
  /// The same, with the close alternatives `matters` keeps (pocketsphinx;
  /// others give none).
  virtual Transcript hear(const Audio& audio, const AlternativeFilter& matters) {
    (void)matters;
    return hear(audio);
  }
};

/// Throws TranscriberError when the model or dictionary cannot be loaded.
std::unique_ptr<Transcriber> makePocketsphinx(const VoiceConfig& config,
                                              const skills::WorldInfo& world);
std::unique_ptr<Transcriber> makeWhisper(const VoiceConfig& config);
/// nullptr for "none".
std::unique_ptr<Transcriber> makeTranscriber(const VoiceConfig& config,
                                             const skills::WorldInfo& world);

/// The JSGF grammar of the commands, with only the words `known` holds
/// (alternatives with other words are left out). Exposed for tests.
std::string commandGrammar(const skills::WorldInfo& world,
                           const std::function<bool(const std::string&)>& known);

/// Whether `text` (lower case words) is a sentence of a JSGF grammar as
/// pocketsphinx reads it. Throws TranscriberError on a grammar it refuses.
bool grammarAccepts(const std::string& grammar, const std::string& text);

/// Word error rate of a hypothesis against a reference (words split on
/// spaces, lower case): (substitutions + deletions + insertions) / reference words.
struct WordErrors {
  int substitutions = 0, deletions = 0, insertions = 0, reference_words = 0;
  WordErrors& operator+=(const WordErrors& o) {
    substitutions += o.substitutions;
    deletions += o.deletions;
    insertions += o.insertions;
    reference_words += o.reference_words;
    return *this;
  }
  double rate() const {
    return reference_words
               ? static_cast<double>(substitutions + deletions + insertions) / reference_words
               : 0.0;
  }
};
WordErrors wordErrors(const std::string& reference, const std::string& hypothesis);

}  // namespace sf::server
