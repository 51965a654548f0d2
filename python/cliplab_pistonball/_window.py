"""What both environments' ``render_mode`` shares: the warning without a
mode, and the pygame window of ``"human"`` (pygame imported only then, so
``rgb_array`` and ``None`` need no pygame)."""

from __future__ import annotations

import gymnasium


class FrameRenderer:
    """``render()`` for an environment whose core draws H x W x 3 uint8
    frames: None with a warning without a mode, the frame for
    ``rgb_array``, the frame shown in a window titled ``caption`` for
    ``human``."""

    def __init__(self, render_mode, width: int, height: int, caption: str):
        self.render_mode = render_mode
        self.width, self.height = width, height
        self.caption = caption
        self._screen = None

    def render(self, draw):
        """``draw()`` gives the flat frame; it is called only with a mode."""
        if self.render_mode is None:
            gymnasium.logger.warn("You are calling render method without specifying any render mode.")
            return None
        frame = draw().reshape(self.height, self.width, 3)
        if self.render_mode == "human":
            self._show(frame)
            return None
        return frame

    def _show(self, frame):
        import pygame

        if self._screen is None:
            pygame.display.init()
            self._screen = pygame.display.set_mode((self.width, self.height))
            pygame.display.set_caption(self.caption)
        surface = pygame.surfarray.make_surface(frame.swapaxes(0, 1))
        self._screen.blit(surface, (0, 0))
        pygame.event.pump()
        pygame.display.flip()

    def close(self):
        if self._screen is not None:
            import pygame

            pygame.display.quit()
            self._screen = None
