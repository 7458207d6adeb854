// festvis player: plays the animated glTF embedded in this page (no network, no modules).
// The page carries: the config (#festvis-config, JSON), the GLB (#festvis-glb, base64) written
// by `festvis export`, with one morph-weight animation per coarticulation model, and the sound
// (#festvis-audio, base64 WAV) or nothing.
(function () {
  'use strict';
  const cfg = JSON.parse(document.getElementById('festvis-config').textContent);

  function bytesOf(id) {
    const el = document.getElementById(id);
    if (!el) return null;
    const text = el.textContent.trim();
    if (!text) return null;
    const bin = atob(text);
    const out = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }

  // ---------------------------------------------------------------- GLB
  function parseGlb(bytes) {
    const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    if (view.getUint32(0, true) !== 0x46546c67 || view.getUint32(4, true) !== 2) {
      throw new Error('not a glTF 2.0 binary');
    }
    const jlen = view.getUint32(12, true);
    const doc = JSON.parse(new TextDecoder().decode(bytes.subarray(20, 20 + jlen)));
    const blen = view.getUint32(20 + jlen, true);
    const binStart = bytes.byteOffset + 28 + jlen;
    const types = {5126: Float32Array, 5123: Uint16Array, 5125: Uint32Array};
    const widths = {SCALAR: 1, VEC2: 2, VEC3: 3};
    function accessor(i) {
      const acc = doc.accessors[i];
      const bv = doc.bufferViews[acc.bufferView];
      const T = types[acc.componentType];
      const start = binStart + (bv.byteOffset || 0) + (acc.byteOffset || 0);
      return {array: new T(bytes.buffer, start, acc.count * widths[acc.type]),
              width: widths[acc.type]};
    }
    function viewBytes(i) {
      const bv = doc.bufferViews[i];
      return new Uint8Array(bytes.buffer, binStart + (bv.byteOffset || 0), bv.byteLength);
    }
    if (binStart - bytes.byteOffset + blen > bytes.byteLength) throw new Error('GLB truncated');
    return {doc, accessor, viewBytes};
  }

  async function loadHead(glb) {
    const {doc, accessor, viewBytes} = glb;
    const prim = doc.meshes[0].primitives[0];
    const geometry = new THREE.BufferGeometry();
    const attr = (i) => { const a = accessor(i); return new THREE.BufferAttribute(a.array, a.width); };
    geometry.setAttribute('position', attr(prim.attributes.POSITION));
    geometry.setAttribute('normal', attr(prim.attributes.NORMAL));
    if (prim.attributes.TEXCOORD_0 !== undefined) geometry.setAttribute('uv', attr(prim.attributes.TEXCOORD_0));
    geometry.setIndex(attr(prim.indices));
    geometry.morphAttributes.position = prim.targets.map((t) => attr(t.POSITION));
    geometry.morphTargetsRelative = true;  // glTF morph targets are displacements
    const material = new THREE.MeshStandardMaterial({roughness: 0.7, metalness: 0.0});
    if (doc.images && doc.images.length) {
      const img = doc.images[0];
      const blob = new Blob([viewBytes(img.bufferView)], {type: img.mimeType});
      const bitmap = await createImageBitmap(blob, {imageOrientation: 'none',
                                                    colorSpaceConversion: 'none'});
      const tex = new THREE.Texture(bitmap);
      tex.flipY = false;  // glTF's texture coordinates start at the image's top-left
      tex.colorSpace = THREE.SRGBColorSpace;
      tex.needsUpdate = true;
      material.map = tex;
    }
    const names = doc.meshes[0].extras.targetNames;
    const tracks = {};
    for (const anim of doc.animations || []) {
      const s = anim.samplers[anim.channels[0].sampler];
      tracks[anim.name] = {times: accessor(s.input).array, weights: accessor(s.output).array};
    }
    return {geometry, material, names, tracks, extras: (doc.extras || {}).festvis || {}};
  }

  // weights at time t: linear between the two keys around t (glTF LINEAR), held at the ends
  function weightsAt(track, n, t, out) {
    const times = track.times, w = track.weights, last = times.length - 1;
    let i = 0;
    if (t <= times[0]) i = 0;
    else if (t >= times[last]) i = last;
    else { while (i < last && times[i + 1] <= t) i++; }
    const j = Math.min(i + 1, last);
    const u = (j === i) ? 0 : Math.min(1, Math.max(0, (t - times[i]) / (times[j] - times[i])));
    for (let c = 0; c < n; c++) out[c] = (1 - u) * w[i * n + c] + u * w[j * n + c];
    return out;
  }

  // ---------------------------------------------------------------- audio
  const audio = {ctx: null, buffer: null, source: null};
  async function loadAudio() {
    const bytes = bytesOf('festvis-audio');
    if (!bytes) return;
    try {
      audio.ctx = new AudioContext();
      audio.buffer = await audio.ctx.decodeAudioData(bytes.buffer.slice(0));
    } catch (e) {
      audio.ctx = null;
      document.getElementById('status').textContent = 'sound could not be decoded: ' + e;
    }
  }
  function audioStart(offset) {
    if (!audio.buffer) return;
    audioStop();
    if (audio.ctx.state === 'suspended') audio.ctx.resume();
    if (offset >= audio.buffer.duration) return;
    audio.source = audio.ctx.createBufferSource();
    audio.source.buffer = audio.buffer;
    audio.source.connect(audio.ctx.destination);
    audio.source.start(0, Math.max(0, offset));
  }
  function audioStop() {
    if (audio.source) { try { audio.source.stop(); } catch (e) { /* already stopped */ } }
    audio.source = null;
  }

  // ---------------------------------------------------------------- scene
  const state = {playing: false, offset: 0, startedAt: 0, view: cfg.view, frames: 0};
  const duration = cfg.n_frames / cfg.fps;
  function now() { return performance.now() / 1000; }
  function time() {
    if (!state.playing) return state.offset;
    const t = now() - state.startedAt;
    if (t >= duration) { state.playing = false; state.offset = duration; audioStop(); updateButtons(); }
    return Math.min(t, duration);
  }

  async function main() {
    const head = await loadHead(parseGlb(bytesOf('festvis-glb')));
    await loadAudio();
    const [W, H] = cfg.size;
    const models = cfg.models;
    const canvas = document.getElementById('view');
    const renderer = new THREE.WebGLRenderer({canvas, antialias: true, preserveDrawingBuffer: true});
    renderer.setPixelRatio(1);
    renderer.setSize(W * models.length, H);
    renderer.outputColorSpace = THREE.SRGBColorSpace;
    renderer.setScissorTest(true);
    const background = new THREE.Color().setRGB(...cfg.background, THREE.SRGBColorSpace);
    const camera = new THREE.PerspectiveCamera(20, W / H, 0.01, 100);
    const panels = models.map((name) => {
      const scene = new THREE.Scene();
      scene.background = background;
      const mesh = new THREE.Mesh(head.geometry, head.material);
      mesh.morphTargetInfluences = new Array(head.names.length).fill(0);
      scene.add(mesh);
      scene.add(new THREE.AmbientLight(0xffffff, cfg.ambient * Math.PI));
      const lights = cfg.lights.map((l) => {
        const light = new THREE.DirectionalLight(0xffffff, l.intensity);
        scene.add(light); scene.add(light.target);
        return light;
      });
      return {name, scene, mesh, lights, track: head.tracks[name], w: new Float32Array(head.names.length)};
    });

    function setView(name) {
      const cam = cfg.cameras[name];
      camera.fov = cam.fov_y; camera.near = cam.near; camera.far = cam.far;
      camera.position.set(...cam.eye); camera.up.set(...cam.up);
      camera.lookAt(new THREE.Vector3(...cam.target));
      camera.updateProjectionMatrix();
      for (const p of panels) {
        p.lights.forEach((light, k) => {
          const d = cam.lights[k];  // direction the light travels, world coordinates
          light.target.position.set(...cam.target);
          light.position.set(cam.target[0] - d[0], cam.target[1] - d[1], cam.target[2] - d[2]);
        });
      }
      state.view = name;
      for (const b of document.querySelectorAll('[data-view]')) b.setAttribute('aria-pressed', String(b.dataset.view === name));
    }

    const slider = document.getElementById('frame');
    slider.max = String(cfg.n_frames - 1);
    const label = document.getElementById('time');
    function phoneAt(t) {
      for (const s of head.extras.segments || []) if (t >= s.start && t < s.end) return s.phone || s.label;
      return '';
    }
    function draw() {
      const t = time();
      panels.forEach((p, k) => {
        weightsAt(p.track, head.names.length, t, p.w);
        for (let c = 0; c < p.w.length; c++) p.mesh.morphTargetInfluences[c] = p.w[c];
        renderer.setViewport(k * W, 0, W, H);
        renderer.setScissor(k * W, 0, W, H);
        renderer.render(p.scene, camera);
      });
      const f = Math.min(cfg.n_frames - 1, Math.round(t * cfg.fps));
      if (state.playing) slider.value = String(f);
      label.textContent = `frame ${f} / ${cfg.n_frames - 1}  ·  ${t.toFixed(2)} s  ·  /${phoneAt(t)}/`;
      state.frames++;
      return t;
    }
    function loop() { draw(); requestAnimationFrame(loop); }

    function play() {
      if (state.playing) return;
      if (state.offset >= duration) state.offset = 0;
      state.startedAt = now() - state.offset;
      state.playing = true;
      audioStart(state.offset);
      updateButtons();
    }
    function pause() {
      if (!state.playing) return;
      state.offset = time();
      state.playing = false;
      audioStop();
      updateButtons();
    }
    function seek(t) {
      const was = state.playing;
      if (was) pause();
      state.offset = Math.min(Math.max(0, t), duration);
      slider.value = String(Math.min(cfg.n_frames - 1, Math.round(state.offset * cfg.fps)));
      if (was) play();
      return draw();
    }
    document.getElementById('play').onclick = () => (state.playing ? pause() : play());
    slider.oninput = () => { pause(); seek(Number(slider.value) / cfg.fps); };
    for (const b of document.querySelectorAll('[data-view]')) b.onclick = () => { setView(b.dataset.view); draw(); };
    document.addEventListener('keydown', (e) => {
      if (e.key === ' ') { e.preventDefault(); document.getElementById('play').click(); }
      if (e.key === 'ArrowRight') seek((Math.round(time() * cfg.fps) + 1) / cfg.fps);
      if (e.key === 'ArrowLeft') seek((Math.round(time() * cfg.fps) - 1) / cfg.fps);
    });
    setView(cfg.view);
    loop();
    window.festvisPlayer = {ready: true, play, pause, seek, time, setView, draw, state,
                            models: models.slice(), hasAudio: !!audio.buffer,
                            frameRate: cfg.fps, nFrames: cfg.n_frames};
  }

  function updateButtons() {
    document.getElementById('play').textContent = state.playing ? 'Pause' : 'Play';
  }

  main().catch((e) => {
    document.getElementById('status').textContent = 'error: ' + e;
    window.festvisPlayer = {ready: false, error: String(e)};
  });
})();
