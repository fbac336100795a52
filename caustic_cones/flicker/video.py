"""Reading flame videos: MP4/AVI files or folders of numbered frames, through OpenCV.

Frames come out as 8-bit BGR arrays (H, W, 3) in file order; a folder's frames are
its .png/.jpg/.jpeg/.tif/.tiff/.bmp files sorted by name.  A video file carries its
frame rate; a folder does not, so its rate must be given.
"""
import os

from ..core.errors import InputError
from ..core.images import read_image
from .spectrum import check_fps

FRAME_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")


def frame_files(folder):
    return sorted(os.path.join(folder, name) for name in os.listdir(folder)
                  if name.lower().endswith(FRAME_SUFFIXES) and not name.startswith("."))


def open_video(path, fps=None):
    """(fps, frame iterator, frame count or None) for a video file or a frame folder.

    ``fps`` overrides the container's rate; it is required for a folder."""
    # libav prints its own lines (e.g. "moov atom not found") for unreadable files;
    # the InputError below says it in one line instead
    os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")
    import cv2

    path = os.fspath(path)
    if os.path.isdir(path):
        files = frame_files(path)
        if not files:
            raise InputError(f"{path}: folder has no image frames ({', '.join(FRAME_SUFFIXES)})")
        if fps is None:
            raise InputError(f"{path}: a frame folder has no frame rate; give --fps")

        def frames():
            first = None
            for file in files:
                image = read_image(file, "frame")
                if first is None:
                    first = image.shape
                elif image.shape != first:
                    raise InputError(f"{file}: frame is {image.shape[1]}x{image.shape[0]} px, the folder's first "
                                     f"frame {os.path.basename(files[0])} is {first[1]}x{first[0]}")
                yield image

        return check_fps(fps, f"{path}: frame rate"), frames(), len(files)
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such video file or frame folder")
    capture = cv2.VideoCapture(path)
    if not capture.isOpened():
        raise InputError(f"{path}: OpenCV cannot open it as a video")
    rate = float(fps) if fps is not None else float(capture.get(cv2.CAP_PROP_FPS) or 0.0)
    if not rate > 0:
        capture.release()
        raise InputError(f"{path}: video has no frame rate; give --fps")
    try:
        rate = check_fps(rate, f"{path}: frame rate")
    except InputError:
        capture.release()
        raise
    count = int(capture.get(cv2.CAP_PROP_FRAME_COUNT) or 0) or None

    def frames():
        try:
            while True:
                ok, image = capture.read()
                if not ok:
                    return
                yield image
        finally:
            capture.release()

    return rate, frames(), count
