"""Speech synthesizers festvis drives: Festival, MBROLA, and the built-in espeak-ng front end."""
