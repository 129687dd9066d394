// Added by viewer/page.py to meshcat's static page (after meshcat's own scripts): the clock,
// "#t=SECONDS" in the URL (open paused at that simulated time; also on a hash change), and
// window.viewerStatus.ready once every scene command is applied and drawn (for tests).
(function () {
  "use strict";
  const config = window.viewerConfig;  // {commands: scene commands in the page, duration: s}
  const status = { ready: false, commands: 0, time: null };
  window.viewerStatus = status;

  // meshcat decodes its embedded commands asynchronously (fetch of data: URLs); count them.
  const handle = viewer.handle_command_bytearray.bind(viewer);
  viewer.handle_command_bytearray = function (bytes) {
    handle(bytes);
    status.commands += 1;
    if (status.commands === config.commands) {
      applyHash();
    }
  };

  function requestedTime() {
    const match = /(?:^#|&)t=([-+0-9.eE]+)/.exec(window.location.hash);
    if (!match || !isFinite(parseFloat(match[1]))) {
      return null;
    }
    return Math.min(Math.max(parseFloat(match[1]), 0), config.duration);
  }

  function applyHash() {
    status.ready = false;
    const t = requestedTime();
    const animator = viewer.animator;
    viewer.gui.open();  // show meshcat's panel: Animations > default > play, pause, time
    if (t !== null) {
      animator.pause();
      animator.seek(t);
      animator.display_progress(t);
    }
    // ready when the scene at that time is on screen: two animation frames later
    requestAnimationFrame(() => requestAnimationFrame(() => {
      status.time = animator.time;
      status.ready = true;
    }));
  }
  window.addEventListener("hashchange", () => {
    if (status.commands === config.commands) {
      applyHash();
    }
  });

  const clock = document.getElementById("viewer-clock");
  function tick() {
    clock.textContent = "t = " + Number(viewer.animator.time).toFixed(2) + " s";
    requestAnimationFrame(tick);
  }
  tick();
})();
