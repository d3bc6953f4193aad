"""Render a frame of a tribodem run folder with OVITO's Python module (docs/ovito.md).

    python examples/ovito_render.py RUN_DIR OUT.png [FRAME]

The grains (dump.lammpstrj) half transparent, coloured by their net charge (`Charge`, the `q`
column), and, for a tribo run, the patches (patch_frames.lammpstrj) coloured red for donors and
blue for acceptors; the view along the drum axis (+x), rendered by OVITO's software ray tracer
(Tachyon: no GPU, no display). Prints the particle counts of both pipelines.
"""

from __future__ import annotations

import sys
from pathlib import Path


def pipelines(run_dir: Path, frame: int = -1):
    """(grain pipeline, patch pipeline or None, frame index): the run's dumps loaded in OVITO."""
    from ovito.io import import_file
    from ovito.modifiers import ColorCodingModifier, ComputePropertyModifier

    grains = import_file(str(run_dir / "dump.lammpstrj"))
    frame = frame % grains.source.num_frames
    top = max(float(abs(grains.compute(frame).particles["Charge"][...]).max()), 1e-30)  # 0 in the middle
    grains.modifiers.append(ColorCodingModifier(property="Charge", gradient=ColorCodingModifier.BlueWhiteRed(),
                                                start_value=-top, end_value=top))
    grains.modifiers.append(ComputePropertyModifier(output_property="Transparency", expressions=["0.5"]))
    patches = None
    if (run_dir / "patch_frames.lammpstrj").is_file():
        patches = import_file(str(run_dir / "patch_frames.lammpstrj"))
        # donors red, acceptors blue (the colours of patches.png and the movies)
        patches.modifiers.append(ComputePropertyModifier(output_property="Color",
                                                         expressions=["donor", "0.1", "1 - donor"]))
    return grains, patches, frame


def render(run_dir: Path, out: Path, frame: int = -1, size=(640, 480)) -> Path:
    from ovito.vis import TachyonRenderer, Viewport

    grains, patches, frame = pipelines(run_dir, frame)
    for pipeline in (grains, patches):
        if pipeline is not None:
            pipeline.add_to_scene()
    # the drum axis is x: look along -x from +x, y to the right, z up (the cross-section of the plots)
    viewport = Viewport(type=Viewport.Type.Ortho, camera_dir=(-1, 0, 0), camera_up=(0, 0, 1))
    viewport.zoom_all(size)
    viewport.render_image(size=size, filename=str(out), frame=frame, background=(1, 1, 1),
                          renderer=TachyonRenderer(ambient_occlusion=False))
    for pipeline in (grains, patches):
        if pipeline is not None:
            pipeline.remove_from_scene()
    return out


if __name__ == "__main__":
    if len(sys.argv) not in (3, 4):
        sys.exit(__doc__.split("\n\n")[1])
    run, png = Path(sys.argv[1]), Path(sys.argv[2])
    grains, patches, frame = pipelines(run, int(sys.argv[3]) if len(sys.argv) == 4 else -1)
    print(f"frame {frame}: {grains.compute(frame).particles.count} grains"
          + (f", {patches.compute(frame).particles.count} patches" if patches else ""))
    render(run, png, frame)
    print(f"rendered {png}")
