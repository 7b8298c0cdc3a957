"""Top-down pygame rendering of the slope plane.  Reads state only; never changes it.

The fall line (x) points down the screen and y across it; the camera follows the skier
down the slope.  Drawn: the corridor edges, the fall-line arrow, the trail of the centre
of mass, both skis at β + γ with their width set by their load share and their colour by
their edge angle (grey flat, red at the edge limit), and a speed read-out with a bar.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled

from wedge_env.task import StepOutput, TaskParams, TaskState

WIDTH, HEIGHT = 600, 600
PX_PER_M = 40.0
SKI_LENGTH_M = 1.6
SKIER_ROW = 0.35  # the skier sits at this fraction of the screen height
BACKGROUND = (236, 244, 252)
CORRIDOR = (70, 110, 200)
TRAIL = (200, 60, 60)
TEXT = (20, 20, 40)


def _import_pygame():
    try:
        import pygame
    except ImportError as err:
        raise DependencyNotInstalled(
            "pygame is not installed, run `pip install wedge-env[render]` (or `pip install pygame`)"
        ) from err
    return pygame


class Renderer:
    """Draws a :class:`TaskState` into a window ("human") or an RGB array ("rgb_array")."""

    def __init__(self, params: TaskParams, render_mode: str, fps: int):
        self.pygame = _import_pygame()
        self.params = params
        self.render_mode = render_mode
        self.fps = fps
        self.screen = None
        self.clock = None
        self.font = None

    def _init(self) -> None:
        pg = self.pygame
        # Only the display and font modules: pygame.init() would also open the audio device.
        if self.render_mode == "human":
            pg.display.init()
            self.screen = pg.display.set_mode((WIDTH, HEIGHT))
            pg.display.set_caption(f"WedgeTurn-{self.params.version}")
            self.clock = pg.time.Clock()
        else:
            self.screen = pg.Surface((WIDTH, HEIGHT))
        pg.font.init()
        self.font = pg.font.Font(None, 22)

    def _to_screen(self, x: float, y: float, x_cam: float) -> tuple[int, int]:
        sx = WIDTH / 2 + y * PX_PER_M
        sy = SKIER_ROW * HEIGHT + (x - x_cam) * PX_PER_M
        return round(sx), round(sy)

    def render(
        self,
        state: TaskState | None,
        last: StepOutput | None,
        trail: list[tuple[float, float]],
    ) -> np.ndarray | None:
        if self.screen is None:
            self._init()
        pg = self.pygame
        surf = self.screen
        surf.fill(BACKGROUND)
        x_cam = 0.0 if state is None else float(state.phys.x)
        w = self.params.corridor_half_width
        # corridor edges and the fall-line arrow
        for side in (-1.0, 1.0):
            sx = self._to_screen(0.0, side * w, x_cam)[0]
            pg.draw.line(surf, CORRIDOR, (sx, 0), (sx, HEIGHT), 3)
        cx = self._to_screen(0.0, 0.0, x_cam)[0]
        pg.draw.line(surf, (170, 185, 210), (cx, 0), (cx, HEIGHT), 1)
        pg.draw.line(surf, CORRIDOR, (30, 40), (30, 110), 3)
        pg.draw.polygon(surf, CORRIDOR, [(22, 105), (38, 105), (30, 122)])
        surf.blit(self.font.render("fall line", True, TEXT), (10, 18))
        if len(trail) > 1:
            pts = [self._to_screen(px, py, x_cam) for px, py in trail[-2000:]]
            pg.draw.lines(surf, TRAIL, False, pts, 2)
        if state is not None:
            self._draw_skis(surf, state, last, x_cam)
            self._draw_speed(surf, state)
        if self.render_mode == "human":
            pg.event.pump()
            self.clock.tick(self.fps)
            pg.display.flip()
            return None
        return np.transpose(np.array(pg.surfarray.pixels3d(surf)), axes=(1, 0, 2)).copy()

    def _draw_skis(self, surf: Any, state: TaskState, last: StepOutput | None, x_cam: float):
        pg = self.pygame
        p = self.params
        c = state.controls if last is None else last.controls
        load_l, gam_l, gam_r = float(c.load_left), float(c.gamma_left), float(c.gamma_right)
        psi_l, psi_r = float(c.psi_left), float(c.psi_right)
        x, y = float(state.phys.x), float(state.phys.y)
        beta = float(state.phys.beta)
        edge_limit = p.max_edge if p.action_mode == "physical" else p.leg_angle
        # Each ski's centre sits 0.15 m beside the CM along p = (−sin β, cos β), which points
        # to the skier's left (ĵ is left of î, Eq. 5); the ski points along β + γ.
        for side, load, gamma, psi in (
            (-1.0, load_l, gam_l, psi_l),
            (1.0, 1.0 - load_l, gam_r, psi_r),
        ):
            ox = x + side * 0.15 * math.sin(beta)
            oy = y - side * 0.15 * math.cos(beta)
            heading = beta + gamma
            tip = (
                ox + SKI_LENGTH_M * 0.5 * math.cos(heading),
                oy + SKI_LENGTH_M * 0.5 * math.sin(heading),
            )
            tail = (
                ox - SKI_LENGTH_M * 0.5 * math.cos(heading),
                oy - SKI_LENGTH_M * 0.5 * math.sin(heading),
            )
            edge = min(max(psi / edge_limit, 0.0), 1.0)
            colour = (int(120 + 135 * edge), int(120 - 100 * edge), int(120 - 100 * edge))
            width = max(2, round(2 + 10 * min(max(load, 0.0), 1.0)))
            pg.draw.line(
                surf, colour, self._to_screen(*tail, x_cam), self._to_screen(*tip, x_cam), width
            )
        pg.draw.circle(surf, TEXT, self._to_screen(x, y, x_cam), 5)

    def _draw_speed(self, surf: Any, state: TaskState) -> None:
        pg = self.pygame
        v, vt = float(state.phys.v), float(state.episode.target_speed)
        beta_deg = math.degrees(float(state.phys.beta))
        text = f"V = {v:4.2f} m/s (target {vt:.1f})   beta = {beta_deg:+5.1f} deg"
        surf.blit(self.font.render(text, True, TEXT), (70, HEIGHT - 30))
        frac = min(max(v / (2.0 * vt), 0.0), 1.0)
        pg.draw.rect(surf, (200, 200, 200), (70, HEIGHT - 50, 300, 12))
        pg.draw.rect(surf, (40, 160, 60), (70, HEIGHT - 50, int(300 * frac), 12))
        pg.draw.line(surf, TEXT, (220, HEIGHT - 54), (220, HEIGHT - 34), 2)
        turns = int(state.turn.count)
        surf.blit(self.font.render(f"turns: {turns}", True, TEXT), (WIDTH - 110, 18))

    def close(self) -> None:
        if self.screen is not None:
            if self.render_mode == "human":
                self.pygame.display.quit()
            self.pygame.font.quit()
            self.screen = None
