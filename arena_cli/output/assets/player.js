/* arena replay player: draws the matches embedded in the page as JSON on a canvas.
 *
 * No network and no libraries: arena_cli/output/replay_player.py inlines this file into the
 * page. Every <div class="arena-player"> that holds a <script type="application/json"
 * class="arena-player-data"> becomes a player. The drawing mirrors the GIF's (replay_gif.py): the
 * same style, geometry and facts (attacks and 2 vs 1s are computed in Python and embedded, so
 * the two never disagree about the rules).
 *
 * URL hash options: #frame=N shows frame N (or "last"), #match=K picks match K, and #selftest
 * drives every player through every frame of every match with its own buttons and slider, and
 * writes what it drew into <pre class="arena-selftest"> (read by tests/test_replay.py).
 */
(function () {
  "use strict";
  if (window.ArenaPlayer) {
    window.ArenaPlayer.initAll(); // a second copy of this script: just pick up new players
    return;
  }

  var SPEEDS = [0.25, 0.5, 1, 2, 4, 8, 16];
  var ROBOTS = ["blue 1", "blue 2", "red 1", "red 2"];
  var TEAM = ["blue", "blue", "red", "red"];
  var TRAILS = ["trail_blue1", "trail_blue2", "trail_red1", "trail_red2"];
  var PLAY = "\u25B6 play", PAUSE = "\u275A\u275A pause";

  function el(tag, cls, text) {
    var node = document.createElement(tag);
    if (cls) node.className = cls;
    if (text !== undefined) node.textContent = text; // never innerHTML: names are user text
    return node;
  }

  function button(label, title) {
    var b = el("button", "ap-btn", label);
    b.type = "button";
    b.title = title;
    b.setAttribute("aria-label", title);
    return b;
  }

  function hashOptions() {
    var out = {};
    (window.location.hash || "").replace(/^#/, "").split("&").forEach(function (part) {
      if (!part) return;
      var kv = part.split("=");
      out[decodeURIComponent(kv[0])] = kv.length > 1 ? decodeURIComponent(kv[1]) : "";
    });
    return out;
  }

  function Player(root) {
    this.root = root;
    this.data = JSON.parse(root.querySelector(".arena-player-data").textContent);
    this.style = this.data.style;
    this.geo = this.data.geometry;
    this.cell = this.data.cell_px;
    this.pad = this.geo.pad;
    this.matchIndex = 0;
    this.frame = 0;
    this.timer = null;
    this.speed = 1;
    this.drawn = []; // the cells of the robots as last drawn, read back from pixels
    this.onDraw = null;
    this.build();
    this.selectMatch(0);
  }

  Player.prototype.build = function () {
    var self = this;
    var map = this.data.map;
    this.cssWidth = map.width * this.cell + 2 * this.pad;
    this.cssHeight = map.height * this.cell + 2 * this.pad;
    var root = this.root;
    root.tabIndex = 0;
    root.classList.add("ap-ready");

    if (this.data.matches.length > 1) {
      var bar = el("div", "ap-matchbar");
      var label = el("label", "ap-label", "match ");
      this.select = el("select", "ap-select");
      this.data.matches.forEach(function (m, k) {
        var opt = el("option", null, (k + 1) + ". " + (m.title || "match " + (k + 1)) +
          " (" + m.outcome + ")");
        opt.value = String(k);
        self.select.appendChild(opt);
      });
      this.select.addEventListener("change", function () {
        self.selectMatch(parseInt(self.select.value, 10));
      });
      label.appendChild(this.select);
      bar.appendChild(label);
      root.appendChild(bar);
    }

    this.canvas = el("canvas", "ap-canvas");
    var dpr = window.devicePixelRatio || 1;
    this.canvas.width = Math.round(this.cssWidth * dpr);
    this.canvas.height = Math.round(this.cssHeight * dpr);
    this.canvas.style.width = this.cssWidth + "px";
    this.canvas.style.aspectRatio = this.cssWidth + " / " + this.cssHeight;
    this.canvas.setAttribute("role", "img");
    this.ctx = this.canvas.getContext("2d");
    this.ctx.scale(dpr, dpr);
    root.appendChild(this.canvas);

    var caption = el("div", "ap-caption");
    this.titleLine = el("div", "ap-title");
    this.namesLine = el("div", "ap-names");
    this.blueName = el("span", "ap-blue");
    this.redName = el("span", "ap-red");
    this.namesLine.appendChild(this.blueName);
    this.namesLine.appendChild(el("span", "ap-vs", "  vs  "));
    this.namesLine.appendChild(this.redName);
    this.statusLine = el("div", "ap-status");
    caption.appendChild(this.titleLine);
    caption.appendChild(this.namesLine);
    caption.appendChild(this.statusLine);
    root.appendChild(caption);

    var controls = el("div", "ap-controls");
    // glyphs every font has: | and the two triangles (U+25C0, U+25B6), bars U+275A
    this.btnFirst = button("|\u25C0", "first frame (Home)");
    this.btnPrev = button("\u25C0", "step back (\u2190)");
    this.btnPlay = button(PLAY, "play / pause (space)");
    this.btnNext = button("\u25B6", "step forward (\u2192)");
    this.btnLast = button("\u25B6|", "last frame (End)");
    this.btnNext.classList.add("ap-next");
    this.btnPrev.classList.add("ap-prev");
    this.btnPlay.classList.add("ap-play");
    this.slider = el("input", "ap-slider");
    this.slider.type = "range";
    this.slider.min = "0";
    this.slider.step = "1";
    this.slider.setAttribute("aria-label", "frame");
    this.counter = el("span", "ap-counter");
    var speedLabel = el("label", "ap-label", "speed ");
    this.speedSelect = el("select", "ap-speed");
    SPEEDS.forEach(function (s) {
      var opt = el("option", null, s + "\u00D7");
      opt.value = String(s);
      if (s === 1) opt.selected = true;
      self.speedSelect.appendChild(opt);
    });
    speedLabel.appendChild(this.speedSelect);
    [this.btnFirst, this.btnPrev, this.btnPlay, this.btnNext, this.btnLast, this.slider,
      this.counter, speedLabel].forEach(function (n) { controls.appendChild(n); });
    root.appendChild(controls);

    this.btnFirst.addEventListener("click", function () { self.pause(); self.show(0); });
    this.btnLast.addEventListener("click", function () { self.pause(); self.show(self.last()); });
    this.btnPrev.addEventListener("click", function () { self.pause(); self.show(self.frame - 1); });
    this.btnNext.addEventListener("click", function () { self.pause(); self.show(self.frame + 1); });
    this.btnPlay.addEventListener("click", function () { self.toggle(); });
    this.slider.addEventListener("input", function () {
      self.pause();
      self.show(parseInt(self.slider.value, 10));
    });
    this.speedSelect.addEventListener("change", function () {
      self.speed = parseFloat(self.speedSelect.value);
      if (self.timer !== null) { self.pause(); self.play(); }
    });
    root.addEventListener("keydown", function (e) {
      if (e.target !== root && e.target !== self.canvas) return; // leave the controls alone
      var keys = {
        " ": function () { self.toggle(); },
        ArrowLeft: function () { self.btnPrev.click(); },
        ArrowRight: function () { self.btnNext.click(); },
        Home: function () { self.btnFirst.click(); },
        End: function () { self.btnLast.click(); }
      };
      if (keys[e.key]) { e.preventDefault(); keys[e.key](); }
    });
    this.background = this.paintBackground();
  };

  Player.prototype.match = function () { return this.data.matches[this.matchIndex]; };
  Player.prototype.last = function () { return this.match().positions.length - 1; };

  Player.prototype.selectMatch = function (k) {
    this.pause();
    this.matchIndex = Math.max(0, Math.min(k, this.data.matches.length - 1));
    if (this.select) this.select.value = String(this.matchIndex);
    var m = this.match();
    this.catches = {};
    var catches = this.catches;
    m.catches.forEach(function (c) { (catches[c[0]] = catches[c[0]] || []).push(c); });
    this.slider.max = String(this.last());
    this.titleLine.textContent = m.title;
    this.titleLine.hidden = !m.title;
    this.blueName.textContent = "blue: " + m.blue;
    this.redName.textContent = "red: " + m.red;
    this.blueName.title = m.blue;
    this.redName.title = m.red;
    this.canvas.setAttribute("aria-label", "replay: blue " + m.blue + " against red " + m.red);
    this.show(0);
  };

  Player.prototype.toggle = function () {
    if (this.timer !== null) this.pause(); else this.play();
  };

  Player.prototype.play = function () {
    var self = this;
    if (this.timer !== null || this.last() === 0) return;
    if (this.frame >= this.last()) this.show(0);
    var ms = 1000 / (this.data.fps * this.speed);
    // setInterval, not requestAnimationFrame: a hidden tab and a headless browser's virtual
    // time both run it, and the frame rate is the replay's, not the screen's
    this.timer = window.setInterval(function () {
      if (self.frame >= self.last()) { self.pause(); return; }
      self.show(self.frame + 1);
      if (self.frame >= self.last()) self.pause();
    }, ms);
    this.btnPlay.textContent = PAUSE;
    this.root.classList.add("ap-playing");
  };

  Player.prototype.pause = function () {
    if (this.timer !== null) window.clearInterval(this.timer);
    var wasPlaying = this.timer !== null;
    this.timer = null;
    if (this.btnPlay) this.btnPlay.textContent = PLAY;
    this.root.classList.remove("ap-playing");
    if (wasPlaying && this.onPause) this.onPause();
  };

  Player.prototype.show = function (t) {
    this.frame = Math.max(0, Math.min(t, this.last()));
    this.slider.value = String(this.frame);
    this.counter.textContent = "frame " + this.frame + " / " + this.last();
    this.draw();
    var m = this.match();
    var status = "step " + this.frame + " / " + this.last();
    var final = this.frame === this.last();
    if (final) status += " \u00B7 " + m.final;
    this.statusLine.textContent = status;
    this.statusLine.className = "ap-status" + (final ? " ap-final ap-" + m.outcome : "");
    if (this.onDraw) this.onDraw(this.frame, this.drawn);
  };

  // -- drawing: the same picture as replay_gif.py's _Painter ----------------------------------
  Player.prototype.centre = function (xy) {
    return [this.pad + (xy[0] + 0.5) * this.cell, this.pad + (xy[1] + 0.5) * this.cell];
  };

  Player.prototype.paintBackground = function () {
    var map = this.data.map, st = this.style, c = this.cell, p = this.pad;
    var dpr = window.devicePixelRatio || 1;
    var off = document.createElement("canvas");
    off.width = this.canvas.width;
    off.height = this.canvas.height;
    var g = off.getContext("2d");
    g.scale(dpr, dpr);
    g.fillStyle = st.page;
    g.fillRect(0, 0, this.cssWidth, this.cssHeight);
    g.fillStyle = st.floor;
    g.fillRect(p, p, map.width * c, map.height * c);
    g.strokeStyle = st.gridline;
    g.lineWidth = 0.5;
    g.beginPath();
    for (var x = 1; x < map.width; x++) { g.moveTo(p + x * c, p); g.lineTo(p + x * c, p + map.height * c); }
    for (var y = 1; y < map.height; y++) { g.moveTo(p, p + y * c); g.lineTo(p + map.width * c, p + y * c); }
    g.stroke();
    g.fillStyle = st.wall;
    g.strokeStyle = st.wall_edge;
    g.lineWidth = 0.5;
    map.walls.forEach(function (row, yy) {
      for (var xx = 0; xx < row.length; xx++) {
        if (row.charAt(xx) === "#") {
          g.fillRect(p + xx * c, p + yy * c, c, c);
          g.strokeRect(p + xx * c + 0.25, p + yy * c + 0.25, c - 0.5, c - 0.5);
        }
      }
    });
    g.strokeStyle = st.border;
    g.lineWidth = 1;
    g.strokeRect(p - 0.5, p - 0.5, map.width * c + 1, map.height * c + 1);
    return off;
  };

  Player.prototype.draw = function () {
    var ctx = this.ctx, st = this.style, geo = this.geo, c = this.cell, self = this;
    var m = this.match(), t = this.frame, pos = m.positions;
    ctx.save();
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.drawImage(this.background, 0, 0);
    ctx.restore();
    ctx.lineCap = "round";
    ctx.lineJoin = "round";

    // spawn markers
    pos[0].forEach(function (xy, r) {
      var q = self.centre(xy);
      ctx.strokeStyle = st[TRAILS[r]];
      ctx.lineWidth = Math.max(1, geo.spawn_radius * c / 2.5);
      ctx.beginPath();
      ctx.arc(q[0], q[1], geo.spawn_radius * c, 0, 2 * Math.PI);
      ctx.stroke();
    });

    // trails: robot 1 solid, robot 2 one dash a move with its gap at the cell centre
    ctx.lineWidth = geo.trail_width * c;
    for (var r = 0; r < 4; r++) {
      ctx.strokeStyle = st[TRAILS[r]];
      ctx.beginPath();
      for (var k = 1; k <= t; k++) {
        var a = this.centre(pos[k - 1][r]), b = this.centre(pos[k][r]);
        if (a[0] === b[0] && a[1] === b[1]) continue;
        if (r % 2 === 0) {
          ctx.moveTo(a[0], a[1]);
          ctx.lineTo(b[0], b[1]);
        } else {
          ctx.moveTo(a[0] + 0.22 * (b[0] - a[0]), a[1] + 0.22 * (b[1] - a[1]));
          ctx.lineTo(a[0] + 0.78 * (b[0] - a[0]), a[1] + 0.78 * (b[1] - a[1]));
        }
      }
      ctx.lineCap = r % 2 === 0 ? "round" : "butt";
      ctx.stroke();
    }
    ctx.lineCap = "round";

    // attack lines, then the 2 vs 1s over them
    var now = pos[t], bits = m.attacks[t], catches = this.catches[t] || [];
    var caught = {};
    catches.forEach(function (cc) {
      var mates = cc[1] === "blue" ? [0, 1] : [2, 3];
      mates.forEach(function (a) { caught[Math.min(a, cc[2]) + "-" + Math.max(a, cc[2])] = true; });
    });
    function attacks(i, j) { return (bits >> (4 * i + j)) & 1; }
    ctx.strokeStyle = st.attack;
    ctx.lineWidth = Math.max(1, geo.attack_width * c);
    [0, 1].forEach(function (i) {
      [2, 3].forEach(function (j) {
        if ((attacks(i, j) || attacks(j, i)) && !caught[i + "-" + j]) {
          var a = self.centre(now[i]), b = self.centre(now[j]);
          ctx.beginPath(); ctx.moveTo(a[0], a[1]); ctx.lineTo(b[0], b[1]); ctx.stroke();
        }
      });
    });
    catches.forEach(function (cc) {
      var mates = cc[1] === "blue" ? [0, 1] : [2, 3], target = self.centre(now[cc[2]]);
      ctx.strokeStyle = st[cc[1]];
      ctx.lineWidth = geo.catch_width * c;
      mates.forEach(function (a) {
        var q = self.centre(now[a]);
        ctx.beginPath(); ctx.moveTo(q[0], q[1]); ctx.lineTo(target[0], target[1]); ctx.stroke();
      });
    });
    catches.forEach(function (cc) {
      var q = self.centre(now[cc[2]]), rr = geo.ring_radius * c, tick = rr * 0.45;
      ctx.strokeStyle = st[cc[1]];
      ctx.lineWidth = geo.ring_width * c;
      ctx.lineCap = "butt";
      ctx.beginPath();
      ctx.arc(q[0], q[1], rr, 0, 2 * Math.PI);
      [[1, 0], [-1, 0], [0, 1], [0, -1]].forEach(function (d) {
        ctx.moveTo(q[0] + d[0] * rr, q[1] + d[1] * rr);
        ctx.lineTo(q[0] + d[0] * (rr + tick), q[1] + d[1] * (rr + tick));
      });
      ctx.stroke();
      ctx.lineCap = "round";
    });

    // robots: robot 1 a disc, robot 2 a rounded square, each with its number
    var rad = geo.robot_radius * c;
    this.drawn = [];
    var health = m.healths ? m.healths[t] : null;
    for (var i = 0; i < 4; i++) {
      var q = this.centre(now[i]);
      ctx.fillStyle = health && health[i] <= 0 ? st.wreck : st[TEAM[i]];
      ctx.strokeStyle = st.label;
      ctx.lineWidth = Math.max(1, rad * 0.16);
      ctx.beginPath();
      if (i % 2 === 0) {
        ctx.arc(q[0], q[1], rad, 0, 2 * Math.PI);
      } else {
        var h = rad * 0.92;
        if (ctx.roundRect) ctx.roundRect(q[0] - h, q[1] - h, 2 * h, 2 * h, rad * 0.3);
        else ctx.rect(q[0] - h, q[1] - h, 2 * h, 2 * h);
      }
      ctx.fill();
      ctx.stroke();
      ctx.fillStyle = st.label;
      ctx.font = "bold " + Math.max(6, Math.round(rad * 1.25)) + "px 'DejaVu Sans', Verdana, sans-serif";
      ctx.textAlign = "center";
      ctx.textBaseline = "middle";
      ctx.fillText(i % 2 === 0 ? "1" : "2", q[0], q[1] + rad * 0.06);

      // what was drawn, read back from the pixel centre: the self-test compares it with the trace
      this.drawn.push([Math.floor((q[0] - this.pad) / c), Math.floor((q[1] - this.pad) / c)]);
    }
    // combat rules: the health left, a bar above each robot in its team's colour, drawn over
    // every robot so that a neighbour above hides none
    for (var b = 0; health && b < 4; b++) {
      var p = this.centre(now[b]);
      var bh = geo.bar_height * c, y1 = p[1] - rad - geo.bar_gap * c;
      ctx.fillStyle = st.health_empty;
      ctx.fillRect(p[0] - rad, y1 - bh, 2 * rad, bh);
      var left = Math.max(0, Math.min(1, health[b] / m.max_health));
      ctx.fillStyle = st[TEAM[b]];
      if (left > 0) ctx.fillRect(p[0] - rad, y1 - bh, 2 * rad * left, bh);
    }
  };

  // -- self-test: every frame of every match, through the player's own controls -------------
  Player.prototype.selfTest = function (done) {
    var self = this, results = [];
    var rect = this.canvas.getBoundingClientRect();
    var report = {
      id: this.root.id,
      layout: {
        left: rect.left + window.scrollX, top: rect.top + window.scrollY,
        width: rect.width, height: rect.height, css_width: this.cssWidth,
        cell: this.cell, pad: this.pad
      },
      matches: results
    };
    for (var k = 0; k < this.data.matches.length; k++) {
      if (this.select) {
        this.select.value = String(k);
        this.select.dispatchEvent(new Event("change"));
      } else {
        this.selectMatch(k);
      }
      this.btnLast.click();
      this.btnFirst.click();
      var frames = [JSON.parse(JSON.stringify(this.drawn))], shown = [this.frame];
      for (var t = 1; t <= this.last(); t++) {
        this.btnNext.click();
        frames.push(JSON.parse(JSON.stringify(this.drawn)));
        shown.push(this.frame);
      }
      var entry = {
        match: this.matchIndex, frames: frames, shown: shown,
        caption: [this.titleLine.textContent, this.namesLine.textContent, this.statusLine.textContent],
        slider_max: parseInt(this.slider.max, 10)
      };
      this.btnNext.click(); // past the end: stays on the last frame
      entry.after_end = this.frame;
      this.btnPrev.click();
      entry.after_back = this.frame;
      this.slider.value = "0";
      this.slider.dispatchEvent(new Event("input"));
      entry.after_slider = this.frame;
      results.push(entry);
    }
    // then real playback, on timers, at the top speed: it must reach the last frame
    this.selectMatch(0);
    this.speedSelect.value = String(SPEEDS[SPEEDS.length - 1]);
    this.speedSelect.dispatchEvent(new Event("change"));
    var played = [];
    if (this.last() === 0) { // a match of no steps has nothing to play
      report.played = played;
      done(report);
      return;
    }
    this.onDraw = function (t) { played.push(t); };
    this.onPause = function () {
      self.onDraw = null;
      self.onPause = null;
      report.played = played;
      done(report);
    };
    this.btnPlay.click();
  };

  var players = [];

  function initAll() {
    var found = document.querySelectorAll(".arena-player:not(.ap-ready)");
    for (var i = 0; i < found.length; i++) {
      try {
        players.push(new Player(found[i]));
      } catch (err) {
        found[i].appendChild(el("p", "ap-error", "replay failed to load: " + err));
      }
    }
    return players;
  }

  function runSelfTest() {
    var left = players.length, violations = [];
    document.addEventListener("securitypolicyviolation", function (e) {
      violations.push(String(e.blockedURI || e.violatedDirective));
    });
    players.forEach(function (p) {
      p.selfTest(function (report) {
        report.resources = performance.getEntriesByType("resource").map(function (e) { return e.name; });
        report.violations = violations;
        var pre = el("pre", "arena-selftest", JSON.stringify(report));
        pre.setAttribute("data-player", p.root.id);
        document.body.appendChild(pre);
        left -= 1;
        if (left === 0) {
          var flag = el("p", null, "selftest done");
          flag.id = "arena-selftest-done";
          document.body.appendChild(flag);
        }
      });
    });
  }

  function start() {
    initAll();
    var opts = hashOptions();
    if ("selftest" in opts) { runSelfTest(); return; }
    players.forEach(function (p) {
      if (opts.match !== undefined) p.selectMatch(parseInt(opts.match, 10) || 0);
      if (opts.frame !== undefined) p.show(opts.frame === "last" ? p.last() : parseInt(opts.frame, 10) || 0);
    });
  }

  window.ArenaPlayer = { initAll: initAll, players: players };
  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", start);
  else start();
})();
