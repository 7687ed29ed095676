"""Drawing of LadleCrane-v0 (pygame, imported lazily): beam with exaggerated deflection, trolley, rope, payload
and cabin.  Nothing here computes physics; it draws the state an env passes.

Only pygame's display (``human``) is initialised, never ``pygame.init()``: that would start the audio mixer too,
which prints ALSA / XDG errors on machines without sound (e.g. under ``gymnasium.utils.env_checker.check_env``).
On a Linux machine with no display at all (neither ``DISPLAY`` nor ``WAYLAND_DISPLAY`` set) a ``human`` window
cannot open: the renderer then warns once and draws offscreen (SDL's ``dummy`` video driver, unless the user chose
one in ``SDL_VIDEODRIVER``), instead of letting SDL print its own errors while it probes for a screen."""

from __future__ import annotations

import math
import os
import sys

import numpy as np
from gymnasium import logger
from gymnasium.error import DependencyNotInstalled

WIDTH, HEIGHT = 800, 400
DEFLECTION_EXAGGERATION = 400.0  # 50 mm of deflection draws as 20 m of span-scale... (see _to_px)


class CraneRenderer:
    def __init__(self, render_mode: str, fps: int = 10):
        try:
            import pygame
        except ImportError as exc:  # pragma: no cover - exercised only without pygame
            raise DependencyNotInstalled(
                'pygame is not installed; run `pip install "ladlecrane[render]"` to render LadleCrane-v0'
            ) from exc
        self.pygame = pygame
        self.render_mode = render_mode
        self.fps = fps
        self.screen = None
        self.clock = None

    def _setup(self):
        pygame = self.pygame
        if self.render_mode == "human":
            if (sys.platform.startswith("linux") and "SDL_VIDEODRIVER" not in os.environ
                    and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))):
                logger.warn("LadleCrane-v0: render_mode='human' on a machine without a display (neither DISPLAY nor "
                            "WAYLAND_DISPLAY is set): drawing offscreen; use render_mode='rgb_array' for frames")
                os.environ["SDL_VIDEODRIVER"] = "dummy"
            pygame.display.init()
            self.screen = pygame.display.set_mode((WIDTH, HEIGHT))
            pygame.display.set_caption("LadleCrane-v0")
        else:
            self.screen = pygame.Surface((WIDTH, HEIGHT))
        self.clock = pygame.time.Clock()

    def draw(self, params, state: dict, rail_limits: tuple[float, float], target: float):
        """Draw one frame of the crane ``params`` in ``state`` (an env's ``physical_state()``) with its rails and
        target [m]: an (HEIGHT, WIDTH, 3) uint8 array in ``rgb_array`` mode, None in ``human`` mode."""
        pygame = self.pygame
        if self.screen is None:
            self._setup()
        p = params
        st = state
        lb = p.beam_length
        margin = 40.0
        scale = (WIDTH - 2 * margin) / lb  # px per metre along the span
        beam_y = 90.0
        n = p.n_modes
        i = np.arange(1, n + 1)
        q = st["modal_coordinates"]

        def deflection(x):
            return float(np.sin(i * math.pi * x / lb) @ q)

        def to_px(x, z):  # z down [m]; deflections are exaggerated by DEFLECTION_EXAGGERATION
            return margin + x * scale, beam_y + z * scale

        surf = self.screen
        surf.fill((255, 255, 255))
        xs = np.linspace(0.0, lb, 60)
        pts = [to_px(x, DEFLECTION_EXAGGERATION * deflection(x) / scale) for x in xs]
        pygame.draw.lines(surf, (40, 40, 40), False, pts, 6)
        for xsup in (0.0, lb):  # supports
            px, py = to_px(xsup, 0.0)
            pygame.draw.polygon(surf, (90, 90, 90), [(px, py + 3), (px - 10, py + 20), (px + 10, py + 20)])
        # rails
        lo, hi = rail_limits
        for xr in (lo, hi):
            px, py = to_px(xr, 0.0)
            pygame.draw.line(surf, (200, 120, 0), (px, py - 25), (px, py - 8), 2)
        # target marker
        tx, ty = to_px(target, 0.0)
        pygame.draw.line(surf, (0, 160, 0), (tx, ty - 40), (tx, HEIGHT - 20), 1)
        # trolley
        xc = float(st["trolley_position"])
        wc = DEFLECTION_EXAGGERATION * deflection(xc) / scale
        cx, cy = to_px(xc, wc)
        pygame.draw.rect(surf, (30, 80, 200), pygame.Rect(cx - 22, cy - 20, 44, 16))
        # rope and payload (rope drawn to scale)
        th = float(st["swing_angle"])
        lp = float(st.get("pendulum_length", p.rope_length))
        bx, by = cx + lp * scale * math.sin(th), cy + lp * scale * math.cos(th)
        pygame.draw.line(surf, (0, 0, 0), (cx, cy), (bx, by), 2)
        radius = 8 + int(6 * min(1.0, p.payload_mass / 40000.0))
        pygame.draw.circle(surf, (180, 30, 30), (int(bx), int(by)), radius)
        # cabin on its spring
        if p.cabin_mass > 0:
            xd = p.cabin_position
            wd = DEFLECTION_EXAGGERATION * deflection(xd) / scale
            ax, ay = to_px(xd, wd)
            stretch = DEFLECTION_EXAGGERATION * float(st["cabin_relative_displacement"]) / scale
            top = ay + 6
            bottom = ay + 28 + stretch
            zig = [(ax + (6 if k % 2 else -6) * (0 < k < 8), top + (bottom - top) * k / 8) for k in range(9)]
            pygame.draw.lines(surf, (60, 60, 60), False, zig, 2)
            pygame.draw.rect(surf, (90, 160, 90), pygame.Rect(ax - 14, bottom, 28, 22))
        if self.render_mode == "human":
            pygame.event.pump()
            pygame.display.flip()
            self.clock.tick(self.fps)
            return None
        return np.transpose(np.array(pygame.surfarray.pixels3d(surf)), axes=(1, 0, 2)).copy()

    def close(self):
        if self.screen is not None and self.render_mode == "human":
            self.pygame.display.quit()
        self.screen = None
