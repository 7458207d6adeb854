;;; festvis_run.scm -- the script `festvis festival' runs as `festival -b festvis_run.scm'.
;;;
;;; Every input comes from an environment variable, so that no text, file name
;;; or voice name is ever read as Scheme code (the text is read by Festival's
;;; own tokenizer from a file, exactly as `festival --tts FILE' would):
;;;
;;;   FESTVIS_PLUGIN        path of festvis.scm
;;;   FESTVIS_OUT           directory for the numbered segment and wave files
;;;   FESTVIS_VOICE         voice name without "voice_" (optional: default voice)
;;;   FESTVIS_TEXT_LATIN1   the text, ISO-8859-1 (for voices that read Latin-1)
;;;   FESTVIS_TEXT_ASCII    the text transliterated to ASCII (for English voices,
;;;                         which spell out letters they do not know)
;;;   FESTVIS_INFO          file to write what was used: voice, language,
;;;                         phone set, silences, text file (one "key value" a line)
;;;
;;; Exit status 3: unknown voice (the message names the available ones).

(gc-status nil)
(set! tts_hooks (list utt.synth))            ; synthesize only, never play
(Parameter.set 'Audio_Method 'Audio_Command)
(Parameter.set 'Audio_Command "true")

(load (getenv "FESTVIS_PLUGIN"))

(set! festvis_run.voice (getenv "FESTVIS_VOICE"))
(if festvis_run.voice
    (if (or (member (intern festvis_run.voice) (voice.list))
            (symbol-bound? (intern (string-append "voice_" festvis_run.voice))))
        (voice.select festvis_run.voice)
        (begin
          (format stderr "festvis-run: unknown voice %s; available: %l\n"
                  festvis_run.voice (voice.list))
          (exit 3))))

(set! festvis_run.language "unknown")
(unwind-protect
 (set! festvis_run.language
       (format nil "%s" (cadr (assoc 'language (cadr (voice.description current-voice))))))
 nil)

(set! festvis_run.text
      (if (string-equal festvis_run.language "english")
          (getenv "FESTVIS_TEXT_ASCII")
          (getenv "FESTVIS_TEXT_LATIN1")))

(let ((fd (fopen (getenv "FESTVIS_INFO") "w")))
  (format fd "voice %s\n" current-voice)
  (format fd "language %s\n" festvis_run.language)
  (format fd "phoneset %s\n" (cadr (car (PhoneSet.description '(name)))))
  (format fd "silences")
  (mapcar (lambda (s) (format fd " %s" s))
          (cadr (car (PhoneSet.description '(silences)))))
  (format fd "\n")
  (format fd "text %s\n" (if (string-equal festvis_run.text (getenv "FESTVIS_TEXT_ASCII"))
                              "ascii" "latin-1"))
  (fclose fd))

(festvis.install (getenv "FESTVIS_OUT"))
(set! festvis_save '(segs utt wave))
(set! festvis_render nil)

(tts_file festvis_run.text nil)
