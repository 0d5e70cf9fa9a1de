// Robot fishing, drawn in the browser from the observation (as Reacher is): the arm seen from the side,
// x (forward) to the right and z up, the directions the arrow keys name. obs = [q2, q4, q6, dq2, dq4, dq6,
// ball x, ball z, ball vx, ball vz, flange x, flange z]. The scene's numbers are those of
// tips/assets/fishing.xml (tests/test_fishing.py checks that they agree).
"use strict";

const FISHING = {
  base: 0.34,                 // base to joint 2 (m)
  segments: [0.4, 0.4, 0.126],
  cupX: 0.78,
  cupBottom: 0.14,
  cupRim: 0.21,
  cupHalfWidth: 0.06,
  wall: 0.005,
  standHalfWidth: 0.065,
  supportHalfWidth: 0.075,
  supportTop: 0.26,
  ball: 0.02,
};

window.drawFishing = function drawFishing(canvas, ctx, obs) {
  const W = 600, H = 420, s = 300, x0 = 0.45, z0 = 0.04;  // 300 px per m; x in [-0.45, 1.55], z in [-0.04, 1.36]
  if (canvas.width !== W || canvas.height !== H) { canvas.width = W; canvas.height = H; }
  const X = (x) => (x + x0) * s, Y = (z) => H - (z + z0) * s;
  const f = FISHING;
  ctx.fillStyle = "#f4f4f0";
  ctx.fillRect(0, 0, W, H);
  ctx.fillStyle = "#d8d8d0";
  ctx.fillRect(0, Y(0), W, H - Y(0));
  // stand, side supports (behind the cup), cup
  const rect = (x1, z1, x2, z2, color) => { ctx.fillStyle = color; ctx.fillRect(X(x1), Y(z2), (x2 - x1) * s, (z2 - z1) * s); };
  rect(f.cupX - f.standHalfWidth, 0, f.cupX + f.standHalfWidth, f.cupBottom - 0.02, "#4d4d4d");
  rect(f.cupX - f.supportHalfWidth, f.cupBottom - 0.02, f.cupX + f.supportHalfWidth, f.supportTop, "#e4e1d6");
  rect(f.cupX - f.cupHalfWidth - f.wall, f.cupBottom - 0.02, f.cupX + f.cupHalfWidth + f.wall, f.cupBottom, "#5a8cc8");
  rect(f.cupX - f.cupHalfWidth - f.wall, f.cupBottom, f.cupX - f.cupHalfWidth, f.cupRim, "#5a8cc8");
  rect(f.cupX + f.cupHalfWidth, f.cupBottom, f.cupX + f.cupHalfWidth + f.wall, f.cupRim, "#5a8cc8");
  // the arm: base column, then joints 2, 4, 6 and the flange by forward kinematics
  rect(-0.09, 0, 0.09, f.base - 0.05, "#4d4d4d");
  const points = [[0, f.base]];
  let angle = 0;
  for (let i = 0; i < 3; i++) {
    angle += obs[i];
    const [px, pz] = points[points.length - 1];
    points.push([px + f.segments[i] * Math.sin(angle), pz + f.segments[i] * Math.cos(angle)]);
  }
  const [ex, ez] = points[3];
  ctx.strokeStyle = "#222";
  ctx.lineWidth = 1.2;
  ctx.beginPath(); ctx.moveTo(X(ex), Y(ez)); ctx.lineTo(X(obs[6]), Y(obs[7])); ctx.stroke();  // the thread
  ctx.lineCap = "round";
  ctx.lineJoin = "round";
  ctx.strokeStyle = "#9aa4ad";
  ctx.lineWidth = 0.09 * s;
  ctx.beginPath();
  points.forEach(([px, pz], i) => (i ? ctx.lineTo(X(px), Y(pz)) : ctx.moveTo(X(px), Y(pz))));
  ctx.stroke();
  ctx.strokeStyle = "#eeeeee";
  ctx.lineWidth = 0.06 * s;
  ctx.stroke();
  const dot = (x, z, r, color) => { ctx.fillStyle = color; ctx.beginPath(); ctx.arc(X(x), Y(z), r, 0, 2 * Math.PI); ctx.fill(); };
  points.slice(0, 3).forEach(([px, pz]) => dot(px, pz, 0.028 * s, "#f08a00"));  // joints 2, 4, 6
  dot(ex, ez, 0.022 * s, "#10a37f");  // the end effector: what the arrow keys move
  dot(obs[6], obs[7], f.ball * s, "#d62828");
};
