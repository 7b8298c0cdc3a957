"""Top-down pygame rendering of the slope plane.  Reads state only; never changes it.

Layout (600 × 600 px): a heads-up band at the top (time, speed against the target, β,
turns and the last turn's size against the target, return so far, slope, validity and,
at the end, the termination reason), the slope view below it, and a legend band at the
bottom.  The slope view is seen from above: the fall line (x) points down the screen and
y to the screen's right, which is the skier's left as they head down towards you.  The
camera keeps the skier at 80 % of the view's height, so most of the
view shows the trail behind.  Each ski is drawn at heading β + γ, labelled L/R, its width
set by its load share and its colour by its edge angle (grey flat → red at the limit).
The corridor edges are drawn where they are; the scale shrinks so that a wide corridor
still fits.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from gymnasium.error import DependencyNotInstalled

from wedge_env.task import TERMINATION_REASONS, StepOutput, TaskParams, TaskState

WIDTH, HEIGHT = 600, 600
HUD_HEIGHT, LEGEND_HEIGHT = 64, 30
MARGIN_PX = 40
SKIER_ROW = 0.8  # the skier sits at this fraction of the slope view's height
SKI_HALF_GAP_M = 0.15  # each ski's centre sits this far beside the centre of mass
BACKGROUND = (236, 244, 252)
BAND = (250, 250, 252)
CORRIDOR = (70, 110, 200)
TRAIL = (200, 60, 60)
TEXT = (20, 20, 40)
INVALID = (200, 40, 40)
VALID = (30, 140, 60)


def import_pygame() -> Any:
    """pygame, or DependencyNotInstalled naming the extra that installs it."""
    try:
        import pygame
    except ImportError as err:
        raise DependencyNotInstalled(
            "pygame is not installed, run `pip install wedge-env[render]` (or `pip install pygame`)"
        ) from err
    return pygame


def _number(value: float, spec: str) -> str:
    """``value`` formatted by ``spec``, with no "−0.0": a value that rounds to zero has no sign."""
    text = format(value, spec)
    return format(0.0, spec) if float(text) == 0.0 else text


def _scale_bar_m(px_per_m: float, longest_px: float = 120.0) -> float:
    """The longest of 1, 2, 5, 10, 20, 50 m that fits in ``longest_px``."""
    return max((m for m in (1.0, 2.0, 5.0, 10.0, 20.0, 50.0) if m * px_per_m <= longest_px),
               default=1.0)  # fmt: skip


def _edge_colour(edge_share: float) -> tuple[int, int, int]:
    e = min(max(edge_share, 0.0), 1.0)
    return int(120 + 135 * e), int(120 - 100 * e), int(120 - 100 * e)


class Renderer:
    """Draws a :class:`TaskState` into a window ("human") or an RGB array ("rgb_array")."""

    def __init__(self, params: TaskParams, render_mode: str, fps: int):
        self.pygame = import_pygame()
        self.params = params
        self.render_mode = render_mode
        self.fps = fps
        self.screen = None
        self.clock = None
        self.font = None
        self.small = None
        view_w = WIDTH - 2 * MARGIN_PX
        self.px_per_m = min(40.0, view_w / (2.0 * params.corridor_half_width))
        self.edge_limit = params.control_limits.psi_left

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
        self.small = pg.font.Font(None, 18)

    def _to_screen(self, x: float, y: float, x_cam: float) -> tuple[int, int]:
        view = HEIGHT - HUD_HEIGHT - LEGEND_HEIGHT
        sx = WIDTH / 2 + y * self.px_per_m
        sy = HUD_HEIGHT + SKIER_ROW * view + (x - x_cam) * self.px_per_m
        return round(sx), round(sy)

    def render(
        self,
        state: TaskState | None,
        last: StepOutput | None,
        trail: list[tuple[float, float]],
        episode_return: float = 0.0,
    ) -> np.ndarray | None:
        if self.screen is None:
            self._init()
        pg = self.pygame
        surf = self.screen
        surf.fill(BACKGROUND)
        x_cam = 0.0 if state is None else float(state.phys.x)
        w = self.params.corridor_half_width
        top, bottom = HUD_HEIGHT, HEIGHT - LEGEND_HEIGHT
        for side in (-1.0, 1.0):
            sx = self._to_screen(0.0, side * w, x_cam)[0]
            pg.draw.line(surf, CORRIDOR, (sx, top), (sx, bottom), 3)
        cx = self._to_screen(0.0, 0.0, x_cam)[0]
        pg.draw.line(surf, (170, 185, 210), (cx, top), (cx, bottom), 1)
        # 1-m ticks down the fall line, so the scale and the motion are visible
        for k in range(math.floor(x_cam) - 20, math.floor(x_cam) + 10):
            sy = self._to_screen(float(k), 0.0, x_cam)[1]
            if top < sy < bottom:
                pg.draw.line(surf, (190, 200, 220), (cx - 4, sy), (cx + 4, sy), 1)
        if len(trail) > 1:
            pts = [self._to_screen(px, py, x_cam) for px, py in trail[-3000:]]
            pg.draw.lines(surf, TRAIL, False, pts, 2)
        self._draw_scale(surf)
        if state is not None:
            self._draw_skis(surf, state, last, x_cam)
        self._draw_hud(surf, state, last, episode_return)
        self._draw_legend(surf)
        if self.render_mode == "human":
            pg.event.pump()
            self.clock.tick(self.fps)
            pg.display.flip()
            return None
        return np.transpose(np.array(pg.surfarray.pixels3d(surf)), axes=(1, 0, 2)).copy()

    def _draw_scale(self, surf: Any) -> None:
        """A metre scale in the slope view's lower left corner."""
        pg = self.pygame
        metres = _scale_bar_m(self.px_per_m)
        length = round(metres * self.px_per_m)
        x0, y0 = 12, HEIGHT - LEGEND_HEIGHT - 14
        pg.draw.line(surf, TEXT, (x0, y0), (x0 + length, y0), 2)
        for x in (x0, x0 + length):
            pg.draw.line(surf, TEXT, (x, y0 - 4), (x, y0 + 4), 2)
        surf.blit(self.small.render(f"{metres:g} m", True, TEXT), (x0 + length + 6, y0 - 6))

    def _draw_skis(self, surf: Any, state: TaskState, last: StepOutput | None, x_cam: float):
        pg = self.pygame
        c = state.controls if last is None else last.controls
        load_l = float(c.load_left)
        x, y, beta = float(state.phys.x), float(state.phys.y), float(state.phys.beta)
        ski = self.params.ski_length
        # The skier's left is p = (−sin β, cos β) (ĵ is left of î, Eq. 5); the left ski
        # sits on that side, the right ski on the other.  Each ski points along β + γ.
        for label, side, load, gamma, psi in (
            ("L", 1.0, load_l, float(c.gamma_left), float(c.psi_left)),
            ("R", -1.0, 1.0 - load_l, float(c.gamma_right), float(c.psi_right)),
        ):
            ox = x - side * SKI_HALF_GAP_M * math.sin(beta)
            oy = y + side * SKI_HALF_GAP_M * math.cos(beta)
            heading = beta + gamma
            dx, dy = 0.5 * ski * math.cos(heading), 0.5 * ski * math.sin(heading)
            tail = self._to_screen(ox - dx, oy - dy, x_cam)
            tip = self._to_screen(ox + dx, oy + dy, x_cam)
            width = max(2, round(2 + 10 * min(max(load, 0.0), 1.0)))
            pg.draw.line(surf, _edge_colour(psi / self.edge_limit), tail, tip, width)
            lx = ox - 0.45 * ski * math.cos(heading) + side * 0.35 * -math.sin(beta)
            ly = oy - 0.45 * ski * math.sin(heading) + side * 0.35 * math.cos(beta)
            sx, sy = self._to_screen(lx, ly, x_cam)
            surf.blit(self.small.render(label, True, TEXT), (sx - 4, sy - 6))
        pg.draw.circle(surf, TEXT, self._to_screen(x, y, x_cam), 5)

    def _draw_hud(
        self, surf: Any, state: TaskState | None, last: StepOutput | None, episode_return: float
    ) -> None:
        pg = self.pygame
        pg.draw.rect(surf, BAND, (0, 0, WIDTH, HUD_HEIGHT))
        pg.draw.line(surf, (200, 205, 215), (0, HUD_HEIGHT), (WIDTH, HUD_HEIGHT), 1)
        if state is None:
            return
        p, ep = state.phys, state.episode
        v, vt = float(p.v), float(ep.target_speed)
        beta, amp = math.degrees(float(p.beta)), math.degrees(float(ep.target_amplitude))
        line1 = (
            f"t {float(p.t):5.1f} s   V {v:4.2f} m/s (target {vt:.1f})   "
            f"beta {_number(beta, '+5.1f')}° (±{amp:.0f})"
        )
        turns = int(state.tracker.count)
        size = f", last {float(state.tracker.prev_dx):.1f} m" if turns else ""
        line2 = (
            f"turns {turns} (target {float(ep.target_turn_length):.1f} m each{size})   "
            f"return {_number(episode_return, '6.1f')}   slope {math.degrees(float(ep.slope)):.0f}°"
        )
        surf.blit(self.font.render(line1, True, TEXT), (10, 8))
        surf.blit(self.font.render(line2, True, TEXT), (10, 28))
        # speed bar: full at twice the target, the target marked
        surf.blit(self.small.render("speed", True, TEXT), (10, 48))
        x0, length = 52, 160
        frac = min(max(v / (2.0 * vt), 0.0), 1.0)
        pg.draw.rect(surf, (205, 205, 205), (x0, 50, length, 8))
        pg.draw.rect(surf, (40, 160, 60), (x0, 50, int(length * frac), 8))
        pg.draw.line(surf, TEXT, (x0 + length // 2, 47), (x0 + length // 2, 61), 2)
        surf.blit(self.small.render("target", True, TEXT), (x0 + length + 6, 48))
        if last is not None and self.params.rules.validity:
            valid = bool(last.validity.valid)
            text = "model validity: " + ("valid" if valid else "outside")
            colour = VALID if valid else INVALID
            surf.blit(self.small.render(text, True, colour), (275, 48))
        if last is not None and int(last.reason) > 0:
            msg = f"episode ended: {TERMINATION_REASONS[int(last.reason)]}"
            image = self.font.render(msg, True, INVALID)
            surf.blit(image, (WIDTH - image.get_width() - 10, HUD_HEIGHT + 8))

    def _draw_legend(self, surf: Any) -> None:
        pg = self.pygame
        y0 = HEIGHT - LEGEND_HEIGHT
        pg.draw.rect(surf, BAND, (0, y0, WIDTH, LEGEND_HEIGHT))
        pg.draw.line(surf, (200, 205, 215), (0, y0), (WIDTH, y0), 1)
        x = 10
        for share, label in ((0.0, "flat"), (1.0, "edge limit")):
            pg.draw.line(surf, _edge_colour(share), (x, y0 + 15), (x + 24, y0 + 15), 6)
            surf.blit(self.small.render(label, True, TEXT), (x + 30, y0 + 9))
            x += 100
        pg.draw.line(surf, TEXT, (x, y0 + 15), (x + 24, y0 + 15), 2)
        pg.draw.line(surf, TEXT, (x + 34, y0 + 15), (x + 58, y0 + 15), 10)
        surf.blit(self.small.render("ski width = load", True, TEXT), (x + 64, y0 + 9))
        x += 190
        pg.draw.line(surf, TRAIL, (x, y0 + 15), (x + 24, y0 + 15), 2)
        surf.blit(self.small.render("trail", True, TEXT), (x + 30, y0 + 9))
        pg.draw.line(surf, CORRIDOR, (x + 80, y0 + 6), (x + 80, y0 + 24), 3)
        surf.blit(self.small.render("corridor", True, TEXT), (x + 88, y0 + 9))

    def close(self) -> None:
        if self.screen is not None:
            if self.render_mode == "human":
                self.pygame.display.quit()
            self.pygame.font.quit()
            self.screen = None


def overlay_text(frame: np.ndarray, rows: list[tuple[str, ...]]) -> np.ndarray:
    """``frame`` (H × W × 3) with a table of ``rows`` (columns aligned) in a pale box at the
    slope view's top left corner (keyboard play's key map); a new array, ``frame`` unchanged."""
    pg = import_pygame()
    pg.font.init()
    font = pg.font.Font(None, 18)
    images = [[font.render(cell, True, TEXT) for cell in row] for row in rows]
    widths = [max(row[c].get_width() for row in images) + 10 for c in range(len(rows[0]))]
    surf = pg.surfarray.make_surface(np.ascontiguousarray(np.transpose(frame, (1, 0, 2))))
    box = pg.Surface((sum(widths) + 8, 15 * len(images) + 8), pg.SRCALPHA)
    box.fill((*BAND, 215))
    surf.blit(box, (6, HUD_HEIGHT + 6))
    for i, row in enumerate(images):
        x = 12
        for image, width in zip(row, widths, strict=True):
            surf.blit(image, (x, HUD_HEIGHT + 10 + 15 * i))
            x += width
    return np.transpose(pg.surfarray.array3d(surf), (1, 0, 2))


def set_window_title(title: str) -> None:
    """Name the open pygame window ``title`` (a no-op without one)."""
    pg = import_pygame()
    if pg.display.get_init() and pg.display.get_surface() is not None:
        if pg.display.get_caption()[0] != title:
            pg.display.set_caption(title)


def tile(frames: tuple[np.ndarray, ...] | list[np.ndarray]) -> np.ndarray:
    """Frames of equal shape in a grid of ⌈√n⌉ columns (blank tiles fill the last row)."""
    cols = math.ceil(math.sqrt(len(frames)))
    rows = math.ceil(len(frames) / cols)
    blank = np.zeros_like(frames[0])
    cells = list(frames) + [blank] * (rows * cols - len(frames))
    return np.concatenate(
        [np.concatenate(cells[r * cols : (r + 1) * cols], axis=1) for r in range(rows)], axis=0
    )
