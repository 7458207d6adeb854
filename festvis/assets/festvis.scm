;;; festvis.scm -- festvis as a plugin inside Festival (2.x, SIOD Scheme)
;;;
;;; For every utterance Festival synthesizes, this plugin writes its phone
;;; segments and its wave into a directory under numbered names, optionally
;;; joins the segments of all utterances on one time axis (a file or standard
;;; output, to match text2wave's joined wave), and on request renders a talking
;;; head video of each utterance by running `festvis render`.
;;;
;;; Where is this file?   festvis festival-plugin --path
;;; A ready snippet:      festvis festival-plugin --dir OUT [--render]
;;;
;;; Use (select the voice first, or let the plugin re-add itself; see below):
;;;
;;;   (load "/path/to/festvis.scm")
;;;   (voice_kal_diphone)
;;;   (festvis.install "out")     ; out/utt0001.segs, out/utt0001.utt, out/utt0001.wav, ...
;;;   (set! festvis_render t)     ; and out/utt0001.mp4 through `festvis render`
;;;   (SayText "Hello world.")
;;;
;;; Voices reset `after_synth_hooks' when they are selected (voice_reset), and
;;; some replace it with a function of their own (kal_diphone: a volume
;;; rescale).  festvis.install appends its hook and keeps what is there, and it
;;; also puts a small guard on `before_synth_hooks' (which voices do not reset)
;;; that re-appends the hook before each utterance if a later voice selection
;;; dropped it.  So installing from ~/.festivalrc, which Festival loads *before*
;;; it selects the default voice, works too, and so does `festival --tts FILE'.
;;;
;;; A failure inside the hook (a directory that cannot be written, a festvis
;;; that fails or is missing) never stops Festival: it is reported on standard
;;; error, once for that utterance, and synthesis goes on.  Nothing is ever
;;; written to standard output unless festvis_stream is "-", so
;;; `text2wave ... -o -' stays a clean wave stream.
;;;
;;; No text, file name or option is ever put into a shell command line: the
;;; render command reads them from environment variables (setenv), so names
;;; with spaces, quotes or other shell characters are safe.
;;;
;;; Settings (plain variables; set! them before or after festvis.install):
;;;
;;;   festvis_output_dir    directory for the numbered files, or nil for none
;;;                         (festvis.install sets it and creates the directory)
;;;   festvis_prefix        file name prefix, default "utt"
;;;   festvis_save          which files to write per utterance, a list of
;;;                         segs (utt.save.segs xlabel), utt (EST utterance),
;;;                         wave (RIFF wave), pho (MBROLA .pho with the F0
;;;                         targets); default (segs utt wave)
;;;   festvis_stream        nil, a file name, or "-" for standard output: the
;;;                         segments of all utterances joined on one time axis
;;;                         (xlabel, like utt.save.segs), each utterance offset
;;;                         by the length of the waves before it
;;;   festvis_render        t: render DIR/uttNNNN.mp4 for every utterance
;;;   festvis_program       the command that runs festvis, a list of words,
;;;                         default ("festvis")
;;;   festvis_render_args   more options for `festvis render', a list of
;;;                         strings, e.g. ("--view" "profile" "--fps" "30")
;;;   festvis_video_suffix  the video file suffix, default ".mp4"
;;;   festvis_verbose       t: one line per utterance on standard error
;;;
;;; The run file DIR/PREFIX.run names this session's utterances: festvis.install
;;; starts a new run, and the first utterance it saves rewrites the file as
;;;   voice NAME / phoneset NAME / then one base name per utterance (uttNNNN)
;;; so `festvis festival --from-dir DIR' takes this run's utterances only, not
;;; those that earlier sessions left in DIR.

(if (and (symbol-bound? 'festvis.uninstall) festvis._installed)
    (festvis.uninstall))  ; loading the file again must not leave the old hook in

(defvar festvis_output_dir nil)
(defvar festvis_prefix "utt")
(defvar festvis_save '(segs utt wave))
(defvar festvis_stream nil)
(defvar festvis_render nil)
(defvar festvis_program '("festvis"))
(defvar festvis_render_args nil)
(defvar festvis_video_suffix ".mp4")
(defvar festvis_verbose nil)

(set! festvis._installed nil)
(set! festvis._counter 0)          ; number of the last utterance written
(set! festvis._last_utt nil)       ; the utterance handled last (hooks may run twice)
(set! festvis._stream_offset 0.0)  ; seconds of wave streamed so far
(set! festvis._stream_started nil)
(set! festvis._run_started nil)    ; has this session written its run file yet?
(set! festvis.version "2")

;;; ------------------------------------------------------------------ hooks

(define (festvis._hook_list hooks)
  "(festvis._hook_list HOOKS)
A hook variable's value as a list of functions: nil, one function, a quoted
lambda form, or a list of those."
  (cond
   ((null hooks) nil)
   ((and (consp hooks) (not (eq? (car hooks) 'lambda))) hooks)
   (t (list hooks))))

(define (festvis._with_hook hooks fn)
  "(festvis._with_hook HOOKS FN)
HOOKS with FN appended, unless it is there already."
  (let ((l (festvis._hook_list hooks)))
    (if (member fn l)
        l
        (append l (list fn)))))

(define (festvis._without_hook hooks fn)
  "(festvis._without_hook HOOKS FN)
HOOKS without FN."
  (let ((out nil))
    (mapcar
     (lambda (h) (if (not (equal? h fn)) (set! out (cons h out))))
     (festvis._hook_list hooks))
    (reverse out)))

(define (festvis._guard utt)
  "(festvis._guard UTT)
Runs before each synthesis: re-appends the festvis hook to after_synth_hooks
if a voice selection has reset that list since festvis.install, and marks a
new synthesis (so that an utterance synthesized again is saved again)."
  (set! festvis._last_utt nil)
  (if festvis._installed
      (set! after_synth_hooks (festvis._with_hook after_synth_hooks festvis.save_utt)))
  utt)

(define (festvis.install dir)
  "(festvis.install DIR)
Write the segments and wave of every synthesized utterance into DIR (created
if missing) as DIR/uttNNNN.segs, .utt, .wav (see festvis_save), numbered from
the first number not used in DIR.  DIR nil writes no per-utterance files (for
festvis_stream alone).  Call it after selecting the voice; existing
after_synth_hooks are kept.  Returns DIR."
  (set! festvis_output_dir dir)
  (if dir (festvis._mkdir dir))
  (set! festvis._installed t)
  (set! festvis._run_started nil)
  (set! before_synth_hooks (festvis._with_hook before_synth_hooks festvis._guard))
  (set! after_synth_hooks (festvis._with_hook after_synth_hooks festvis.save_utt))
  dir)

(define (festvis.stream target)
  "(festvis.stream TARGET)
Also write the segments of all following utterances joined on one time axis
to TARGET, a file name or \"-\" for standard output (see festvis_stream), and
install the hook if it is not installed.  Returns TARGET."
  (set! festvis_stream target)
  (set! festvis._stream_offset 0.0)
  (set! festvis._stream_started nil)
  (if (not festvis._installed) (festvis.install festvis_output_dir))
  target)

(define (festvis.uninstall)
  "(festvis.uninstall)
Remove the festvis hooks; the other hooks stay."
  (set! festvis._installed nil)
  (set! after_synth_hooks (festvis._without_hook after_synth_hooks festvis.save_utt))
  (set! before_synth_hooks (festvis._without_hook before_synth_hooks festvis._guard))
  t)

(define (festvis.installed)
  "(festvis.installed)
t when the festvis hook is in after_synth_hooks now."
  (if (member festvis.save_utt (festvis._hook_list after_synth_hooks)) t nil))

;;; ---------------------------------------------------------- the main hook

(define (festvis.save_utt utt)
  "(festvis.save_utt UTT)
The after_synth hook: write UTT's files (and video) as configured.  Returns
UTT unchanged.  Runs once per utterance even where a synthesis method applies
after_synth_hooks twice (MBROLA_Synth does).  Errors are reported, never
raised."
  (if (not (eq? utt festvis._last_utt))
      (begin
        (set! festvis._last_utt utt)
        (set! festvis._files nil)
        (unwind-protect
         (festvis._process utt)
         (festvis._save_failed))))
  utt)

(define (festvis._process utt)
  (let ((base nil))
    (if festvis_output_dir
        (begin
          (set! base (festvis._next_base))
          (if (member 'segs festvis_save)
              (festvis._write (string-append base ".segs") 'segs utt))
          (if (member 'utt festvis_save)
              (festvis._write (string-append base ".utt") 'utt utt))
          (if (member 'pho festvis_save)
              (festvis._write (string-append base ".pho") 'pho utt))
          (if (member 'wave festvis_save)
              (festvis._write (string-append base ".wav") 'wave utt))
          (festvis._record_run base)))
    (if festvis_stream
        (unwind-protect
         (festvis._stream_utt utt)
         (format stderr "festvis.scm: could not write the segments to the stream %s (the error is above); Festival goes on\n"
                 festvis_stream)))
    (if festvis_verbose
        (format stderr "festvis: %s: %d segments, %.3f s\n"
                (if base base "(stream)")
                (length (utt.relation.items utt 'Segment))
                (festvis._utt_seconds utt)))
    (if (and festvis_render base) (festvis._render base))))

(define (festvis._write path kind utt)
  (set! festvis._files (cons path festvis._files))
  (cond
   ((eq? kind 'segs) (utt.save.segs utt path))
   ((eq? kind 'utt) (utt.save utt path))
   ((eq? kind 'pho) (require 'mbrola) (save_segments_mbrola utt path))
   ((eq? kind 'wave) (utt.save.wave utt path 'riff))))

(define (festvis._record_run base)
  ;; Add BASE's file name to DIR/PREFIX.run; the session's first one starts the file anew.
  (let ((fd (fopen (path-append festvis_output_dir
                                (string-append festvis_prefix ".run"))
                   (if festvis._run_started "a" "w"))))
    (if (not festvis._run_started)
        (begin
          (format fd "voice %s\n" current-voice)
          (format fd "phoneset %s\n" (cadr (car (PhoneSet.description '(name)))))))
    (set! festvis._run_started t)
    (format fd "%s\n" (basename base))
    (fclose fd)))

(define (festvis._save_failed)
  ;; After an error: remove this utterance's partial files, say so once, go on.
  (mapcar (lambda (f) (if (probe_file f) (delete-file f))) festvis._files)
  (format stderr "festvis.scm: could not save utterance %d (the error is above); no files were kept for it, and Festival goes on\n"
          festvis._counter)
  nil)

(define (festvis._next_base)
  ;; DIR/prefixNNNN for the first number after the last one whose files do not exist.
  (let ((base nil))
    (while (not base)
      (set! festvis._counter (+ festvis._counter 1))
      (let ((b (path-append festvis_output_dir
                            (format nil "%s%04d" festvis_prefix festvis._counter))))
        (if (not (or (probe_file (string-append b ".segs"))
                     (probe_file (string-append b ".utt"))
                     (probe_file (string-append b ".pho"))
                     (probe_file (string-append b ".wav"))
                     (probe_file (string-append b festvis_video_suffix))))
            (set! base b))))
    base))

(define (festvis._utt_seconds utt)
  ;; Length of UTT's wave in seconds (the end of its last segment if it has no wave).
  (let ((info nil) (segs (utt.relation.items utt 'Segment)) (secs 0.0))
    (if segs (set! secs (item.feat (car (last segs)) 'end)))
    (unwind-protect
     (begin
       (set! info (wave.info (utt.wave utt)))
       (set! secs (/ (cadr (assoc 'num_samples info))
                     (cadr (assoc 'sample_rate info)))))
     nil)
    secs))

(define (festvis._stream_utt utt)
  (let ((fd (if (string-equal festvis_stream "-")
                t
                (fopen festvis_stream (if festvis._stream_started "a" "w")))))
    (if (not festvis._stream_started) (format fd "#\n"))
    (set! festvis._stream_started t)
    (mapcar
     (lambda (s)
       (format fd "%.4f 100 %s\n" (+ festvis._stream_offset (item.feat s 'end)) (item.name s)))
     (utt.relation.items utt 'Segment))
    (if (eq? fd t) (fflush nil) (fclose fd))
    (set! festvis._stream_offset (+ festvis._stream_offset (festvis._utt_seconds utt)))))

;;; -------------------------------------------------------------- rendering

(define (festvis._setenv_list prefix words)
  ;; Put WORDS into $PREFIX0, $PREFIX1, ...; return the shell text "$PREFIX0" "$PREFIX1" ...
  (let ((i 0) (text ""))
    (mapcar
     (lambda (w)
       (let ((name (format nil "%s%d" prefix i)))
         (setenv name (format nil "%s" w))
         (set! text (string-append text " \"$" name "\""))
         (set! i (+ i 1))))
     words)
    text))

(define (festvis._render base)
  ;; Run `festvis -q render BASE.segs (else .utt) --audio BASE.wav -o BASE.mp4 ARGS...'.
  ;; Every name travels in an environment variable; the shell line is fixed text.
  (let ((input (cond ((member 'segs festvis_save) (string-append base ".segs"))
                     ((member 'utt festvis_save) (string-append base ".utt"))
                     (t nil)))
        (status (string-append base ".festvis-status"))
        (video (string-append base festvis_video_suffix)))
    (if (or (not input) (not (member 'wave festvis_save)))
        (format stderr "festvis.scm: festvis_render needs segs or utt, and wave, in festvis_save; %s was not rendered\n" video)
        (begin
          (if (probe_file status) (delete-file status))
          (setenv "FESTVIS_IN" input)
          (setenv "FESTVIS_AUDIO" (string-append base ".wav"))
          (setenv "FESTVIS_VIDEO" video)
          (setenv "FESTVIS_STATUS" status)
          (system
           (string-append
            (festvis._setenv_list "FESTVIS_PROGRAM" festvis_program)
            " -q render \"$FESTVIS_IN\" --audio \"$FESTVIS_AUDIO\" -o \"$FESTVIS_VIDEO\""
            (festvis._setenv_list "FESTVIS_ARG" festvis_render_args)
            " </dev/null 1>&2 || echo $? > \"$FESTVIS_STATUS\""))
          (if (probe_file status)
              (let ((code (load status t)))
                (delete-file status)
                (set! code (if code (car code) "?"))
                (if (equal? code 127)
                    (format stderr "festvis.scm: rendering %s failed: festvis could not be run (set festvis_program, now %l); the segments and the wave are kept, and Festival goes on\n"
                            video festvis_program)
                    (format stderr "festvis.scm: rendering %s failed (festvis exit status %l, its message is above); the segments and the wave are kept, and Festival goes on\n"
                            video code))))))))

(define (festvis._mkdir dir)
  ;; mkdir -p DIR, the name passed through the environment.
  (if (not (probe_file dir))
      (begin
        (setenv "FESTVIS_MKDIR" dir)
        (system "mkdir -p -- \"$FESTVIS_MKDIR\" 1>&2")
        (if (not (probe_file dir))
            (format stderr "festvis.scm: cannot create the directory %s; utterances will not be saved\n" dir)))))

(provide 'festvis)
