"""From a real RGB-D human video to a screw action (paper section IV-A).

Modules: :mod:`~screwjax.video.recording` (load/validate a folder),
:mod:`~screwjax.video.tracking` (hand-tracker interface, MediaPipe backend, left/right
assignment), :mod:`~screwjax.video.lifting` (3D wrist poses in the base frame),
:mod:`~screwjax.video.contact` (grasp points, table removal, object cloud) and
:mod:`~screwjax.video.pipeline` (:func:`extract_demo`).

Nothing here imports MediaPipe at import time; it is loaded only when the MediaPipe
backend is constructed (``pip install -e ".[video]"``).
"""
from screwjax.video.recording import Intrinsics, Recording, load_recording
from screwjax.video.tracking import HandDetection, HandDetector, MediaPipeHands, assign_hands, mediapipe_available
from screwjax.video.lifting import backproject, project, sample_depth, lift_hand, clean_trajectory
from screwjax.video.contact import fit_plane_ransac, resample_cloud, voxel_components, hand_mask

__all__ = ["Intrinsics", "Recording", "load_recording", "HandDetection", "HandDetector", "MediaPipeHands",
           "assign_hands", "mediapipe_available", "backproject", "project", "sample_depth", "lift_hand",
           "clean_trajectory", "fit_plane_ransac", "resample_cloud", "voxel_components", "hand_mask"]
