# services/speech_intent: targets are listed here as they are built.
