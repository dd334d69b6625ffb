"""The software pipeline: one module per stage, and the render loop that calls them in order.

``draw`` is the loop (read it top to bottom); ``clip``, ``viewport``, ``cull``, ``rasterize``, ``fragment``,
``merge`` and ``framebuffer`` are the stages; ``inspect`` lists the fragments at one pixel.
"""
