"""File side of ``asc perceive``: read a camera file and images, run the corridor and doorpost
pipeline of ``perception`` on each, and write the overlays (figures 3.4 and 3.14)."""

from __future__ import annotations

import io
import warnings
from pathlib import Path

import cv2
import numpy as np
from PIL import Image, UnidentifiedImageError

from perception.camera import PinholeCamera
from perception.corridor import CorridorResult, draw_corridor, extract_corridor
from perception.doorposts import detect_doorposts, draw_doorposts
from perception.lines import detect_segments

from .config import CameraSpec, ConfigError, _read_yaml, validate


INTRINSICS = ("width", "height", "fx", "fy", "cx", "cy")

# The largest image decoded: 4096 x 4096 pixels (16.8 MP, a 12 MP phone photo and 4K video pass).
# The pipeline needs about 40 MB and 0.15 s per megapixel (8000 x 8000 took 1.9 GB and 7 s), and
# nothing it measures gets better past a few megapixels; resize bigger images first.
MAX_PIXELS = 4096 * 4096
MAX_FILE_BYTES = 256 * 2**20  # read whole before the header is parsed; an image under the cap is far smaller
# The smallest image, as a fraction of the camera's width and height: a rendered 640 x 480
# corridor still gives its features at 1/6 of that size and loses them at 1/8, and a photo is
# noisier than a render. A smaller image (a thumbnail, a 1 x 1 image) is refused, not rescaled.
MIN_SCALE = 0.25


def load_camera(path: Path) -> PinholeCamera:
    """The camera of a camera file (validated as :class:`sim.config.CameraSpec`)."""
    raw = _read_yaml(Path(path), "camera")
    missing = [k for k in INTRINSICS if not isinstance(raw, dict) or k not in raw]
    if missing:  # the defaults of CameraSpec are the thesis camera's, not this image's
        raise ConfigError(f"camera {Path(path).name}: missing {', '.join(missing)}")
    data = validate(CameraSpec, raw, f"camera {Path(path).name}")
    try:
        return PinholeCamera.from_dict(data.model_dump())
    except ValueError as exc:
        raise ConfigError(f"camera {Path(path).name}: {exc}") from None


def fit_camera(camera: PinholeCamera, width: int, height: int) -> PinholeCamera:
    """The camera for an image of ``width`` x ``height``: the camera itself, or the camera
    scaled to it when the image is a resized one (same aspect ratio); ValueError otherwise."""
    if (width, height) == (camera.width, camera.height):
        return camera
    factor = width / camera.width
    if abs(height - factor * camera.height) > 1.0:
        raise ValueError(f"image is {width} x {height} but the camera is {camera.width} x {camera.height}")
    return camera.scaled(factor)


def _num(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def perceive_image(image: np.ndarray, camera: PinholeCamera, width: float | None = None):
    """(row dict, corridor result, doorposts) of one BGR image."""
    cam = fit_camera(camera, image.shape[1], image.shape[0])
    img = cam.undistort_image(image)
    seg = detect_segments(img)
    res: CorridorResult = extract_corridor(seg, cam, width=width)
    # a doorpost is where a door frame meets the floor: on the corridor's wall/floor boundaries
    posts = detect_doorposts(img, seg, cam, floor=res.floor_lines())
    vp = res.vp
    row = {
        "valid": bool(res.valid),
        "vp_px": [float(v) for v in vp.px] if vp.valid and np.all(np.isfinite(vp.px)) else None,
        "x_f": _num(res.x_f) if res.valid else None,
        "theta_m": _num(res.theta_m) if res.valid else None,
        "theta_l": _num(res.theta_l) if res.valid else None,
        "theta_r": _num(res.theta_r) if res.valid else None,
        "rho_m": _num(res.rho_m) if res.valid else None,
        "width": _num(res.width) if res.valid else None,
        "confidence": float(res.confidence),
        "doorposts": [
            {"phi_d": p.feature.phi_d, "r": p.feature.r, "foot_px": [float(p.foot[0]), float(p.foot[1])],
             "confidence": p.feature.confidence}
            for p in posts
        ],
    }
    return row, res, posts, img, cam


def image_size(data: bytes) -> tuple[int, int]:
    """(width, height) of an encoded image from its header, without decoding the pixels;
    ValueError when no image format's header is found."""
    try:
        with warnings.catch_warnings():
            # PIL warns of (or refuses) a header whose size it thinks a decompression bomb:
            # the size alone is what is wanted here, and it is judged against MAX_PIXELS
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(data)) as im:
                return im.size
    except Image.DecompressionBombError:  # a header claiming far more than MAX_PIXELS
        raise ValueError(f"image is above the {MAX_PIXELS / 1e6:.1f} MP asc perceive decodes "
                         "(its header claims a decompression bomb's size)") from None
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError):
        raise ValueError("not an image (no header of an image format found)") from None


def check_size(width: int, height: int, camera: PinholeCamera) -> None:
    """Refuse, before decoding, an image above :data:`MAX_PIXELS` or below :data:`MIN_SCALE`
    of the camera's size (ValueError)."""
    if width * height > MAX_PIXELS:
        raise ValueError(f"image is {width} x {height}: above the {MAX_PIXELS / 1e6:.1f} MP asc perceive "
                         f"decodes (4096 x 4096); resize it first")
    if width * height < MIN_SCALE**2 * camera.width * camera.height:
        raise ValueError(f"image is {width} x {height}, far smaller than the camera's {camera.width} x "
                         f"{camera.height} (at least {MIN_SCALE:g} of its width and height)")


def perceive_file(path: Path, camera: PinholeCamera, overlay: Path | None = None, width: float | None = None) -> dict:
    """The features of the image file ``path``; ValueError when it cannot be read or its size
    (read from the header, before decoding) is refused by :func:`check_size`."""
    try:
        if Path(path).stat().st_size > MAX_FILE_BYTES:
            raise ValueError(f"file is over {MAX_FILE_BYTES // 2**20} MiB: too large for an image asc perceive decodes")
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise ValueError(f"cannot read the file ({exc.strerror})") from None
    check_size(*image_size(raw), camera)
    image = cv2.imdecode(np.frombuffer(raw, dtype=np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError("cannot decode the image (a format or a variant OpenCV does not read, or a damaged file)")
    row, res, posts, img, cam = perceive_image(image, camera, width)
    if overlay is not None:
        overlay.mkdir(parents=True, exist_ok=True)
        out = draw_doorposts(draw_corridor(img, res, cam), posts)
        target = overlay / f"{Path(path).stem}_overlay.png"
        if not cv2.imwrite(str(target), out):
            raise OSError(f"cannot write {target}")
    return {"image": str(path), **row}
