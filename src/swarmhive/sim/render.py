"""What the leader's camera sees: grayscale frames of the floor, the robot, its pad and the tag.

Geometry is exact for the pinhole model of `swarmhive.vision.Camera`: planes (floor, tag) are
drawn with homographies of pre-built textures (cv2.warpPerspective), the robot's cylinder and
pad as projected convex polygons (cv2.fillConvexPoly with sub-pixel vertices), all clipped at a
near plane. With a non-zero distortion the ideal image is remapped through the distortion.

Photometry, cheap on purpose (this runs 30 times per simulated second in every trial): scene
grey levels scaled by the exposure, motion blur as a line kernel over the tag's region, whose
length and direction are the tag's pixel displacement during the exposure (from the relative
velocities and body rates), optional Gaussian defocus, additive sensor noise from a table
drawn once from the trial's generator and read at random offsets.

Frames: world z up; platform frame at the pad centre on the pad surface, x along the heading;
camera frame as OpenCV; the tag's pose on the platform from `swarmhive.vision.tags`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from swarmhive.config import Scenario
from swarmhive.geometry import Pose, camera_in_body
from swarmhive.sim.robot import PlatformState
from swarmhive.vision.camera import Camera
from swarmhive.vision.tags import CELLS_TOTAL, tag36h11_texture, tag_in_platform


@dataclass(frozen=True)
class LeaderState:
    """The camera-carrying drone at a frame's mid-exposure: `position` (3,) m and `quaternion`
    (4,) x, y, z, w in the world, `velocity` (3,) m/s in the world, `body_rates` (3,) rad/s in
    its body frame (the motion that blurs the frame)."""

    position: np.ndarray
    quaternion: np.ndarray
    velocity: np.ndarray
    body_rates: np.ndarray

_NEAR_M = 0.02  # near clipping plane of the camera, m
_FLOOR_TEXEL_M = 0.02  # floor texture resolution, m per texel (a 20.48 m tile, wrapped)
_FLOOR_TEXELS = 1024
_SKY_RAY_Z = -0.02  # rays rising above this world-z slope show the background (far floor)
_SIDES = 32  # facets of the robot's cylinder
_SUBPIXEL_BITS = 4  # fillConvexPoly fixed-point vertices: 1/16 px
_TEXELS_PER_CELL = (1, 2, 4, 8, 16, 32, 64)  # tag texture pyramid ("mipmaps")
# Samples per pixel (per axis) for the tag by its projected size (px): area integration where
# the tag is small and its corners' sub-pixel accuracy matters, cheap where it fills the frame.
_SUPERSAMPLING = ((120.0, 4), (300.0, 2), (np.inf, 1))
_REFERENCE_EXPOSURE_S = 0.008  # exposure at which scene grey levels below are reached
# Scene grey levels (0-255) at the reference exposure: a lit lab with a matte tag print.
_TAG_WHITE, _TAG_BLACK = 210, 30
_PAD_GREY, _BODY_GREY_MIN, _BODY_GREY_MAX = 160, 50, 120
_TAG_BACK_GREY = 90
_NOISE_MARGIN = 64  # the noise table is this much larger than the frame on each axis


def _quat_matrix(quat) -> np.ndarray:
    """Rotation matrix of a unit quaternion (x, y, z, w); plain numpy, cheaper than scipy's
    Rotation for one pose in a loop that runs every frame."""
    x, y, z, w = np.asarray(quat, dtype=float) / np.linalg.norm(quat)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _tileable_texture(rng: np.random.Generator, shape: tuple[int, int], mean: float, std: float,
                      cutoff: float) -> np.ndarray:
    """Band-limited noise, periodic over `shape` texels (filtered in the Fourier domain);
    `cutoff` in cycles per texel."""
    spectrum = np.fft.fft2(rng.standard_normal(shape))
    radius = np.hypot(np.fft.fftfreq(shape[0])[:, None], np.fft.fftfreq(shape[1])[None, :])
    field = np.real(np.fft.ifft2(spectrum * np.exp(-(radius / cutoff) ** 2)))
    field = (field - field.mean()) / field.std()
    return np.clip(mean + std * field, 0, 255).astype(np.uint8)


@lru_cache(maxsize=4)
def _scene_textures(width: int, height: int, fx: float) -> tuple[np.ndarray, np.ndarray, int]:
    """(floor texture, background panorama, panorama width px) for a camera of this size and
    focal length (px). Scene assets are fixed, not random draws of a trial: a fixed seed makes
    them the same in every trial, so they take nothing from the trial's generator, and a
    process that flies many trials (a campaign worker) builds them once. Read-only arrays."""
    assets = np.random.default_rng(20240611)
    floor = _tileable_texture(assets, (_FLOOR_TEXELS, _FLOOR_TEXELS), 105.0, 28.0, 0.08)
    # Background: a cylindrical panorama, one turn of yaw wide, 3 frames high, drawn at a
    # quarter of the resolution (it is smooth) and wrapped by one frame width.
    pan_width = 4 * int(np.ceil(2 * np.pi * fx / 4))
    coarse = _tileable_texture(assets, (3 * height // 4, pan_width // 4), 140.0, 25.0, 0.08)
    panorama = cv2.resize(coarse, (pan_width, 3 * height // 4 * 4),
                          interpolation=cv2.INTER_LINEAR)
    panorama = np.hstack([panorama, panorama[:, :width]])
    floor.flags.writeable = False
    panorama.flags.writeable = False
    return floor, panorama, pan_width


def _clip_near(polygon: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman clip of a camera-frame polygon (n, 3) to z >= near."""
    inside = polygon[:, 2] >= _NEAR_M
    if inside.all():
        return polygon
    out = []
    for i in range(len(polygon)):
        a, b = polygon[i], polygon[(i + 1) % len(polygon)]
        if a[2] >= _NEAR_M:
            out.append(a)
        if (a[2] >= _NEAR_M) != (b[2] >= _NEAR_M):
            out.append(a + (b - a) * (_NEAR_M - a[2]) / (b[2] - a[2]))
    return np.array(out).reshape(-1, 3)


def _line_kernel(displacement_px: np.ndarray) -> np.ndarray:
    """Normalised kernel of a uniform motion along `displacement_px` (2,), centred."""
    length = float(np.hypot(*displacement_px))
    half = int(np.ceil(length / 2)) + 1
    kernel = np.zeros((2 * half + 1, 2 * half + 1), np.float32)
    samples = np.linspace(-0.5, 0.5, max(int(length * 4), 2))[:, None] * displacement_px + half
    # Bilinear splat of the samples so that fractional lengths blur by fractional amounts.
    base = np.floor(samples).astype(int)
    frac = samples - base
    for dx, dy in ((0, 0), (1, 0), (0, 1), (1, 1)):
        weight = np.abs(1 - dx - frac[:, 0]) * np.abs(1 - dy - frac[:, 1])
        np.add.at(kernel, (base[:, 1] + dy, base[:, 0] + dx), weight)
    return kernel / kernel.sum()


def draw_textured_plane(frame: np.ndarray, texture: np.ndarray, K: np.ndarray, r: np.ndarray,
                        t: np.ndarray, plane_from_texel: np.ndarray,
                        box: tuple[int, int, int, int], ss: int) -> None:
    """Draw a planar `texture` seen by the ideal pinhole camera `K` into `frame`'s `box`
    (x0, y0, x1, y1 px, x1 and y1 exclusive), in place; pixels outside the plane keep what
    they show. The plane is z = 0 of a frame at rotation `r` (3, 3) and position `t` (3,) in
    the camera frame; `plane_from_texel` (3, 3) maps a texel's centre (u, v, 1) to (x, y, 1)
    metres on the plane. Each pixel integrates the light over its area: the texture is warped
    at `ss` x `ss` samples per pixel and box-filtered down (INTER_AREA)."""
    x0, y0, x1, y1 = box
    plane = np.column_stack([r[:, 0], r[:, 1], t])
    # Frame pixel x (centre) -> sample xs = ss (x - x0 + 0.5) - 0.5 of the patch.
    offset = 0.5 * (ss - 1)
    shift = np.array([[ss, 0, offset - ss * x0], [0, ss, offset - ss * y0], [0, 0, 1]])
    homography = shift @ K @ plane @ plane_from_texel
    region = frame[y0:y1, x0:x1]
    size = ((x1 - x0) * ss, (y1 - y0) * ss)
    patch = cv2.resize(region, size, interpolation=cv2.INTER_NEAREST) if ss > 1 \
        else region.copy()
    cv2.warpPerspective(texture, homography, size, dst=patch, flags=cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_TRANSPARENT)
    region[:] = cv2.resize(patch, (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA) \
        if ss > 1 else patch


def distortion_maps(camera: Camera, margin_px: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """cv2.remap maps that distort an ideal pinhole image of `camera`: for each distorted
    output pixel, where it lies in the ideal image. With `margin_px`, the ideal image is that
    much larger on every side (its principal point shifted by the margin), so that what a
    barrel distortion pulls in from beyond the ideal frame's edges is drawn too."""
    grid = np.stack(np.meshgrid(np.arange(camera.width), np.arange(camera.height)), -1)
    ideal = camera.undistort_points(grid.reshape(-1, 2).astype(float)) + margin_px
    maps = ideal.reshape(camera.height, camera.width, 2).astype(np.float32)
    # opencv-python's stub wants an array for map2; OpenCV documents None (no second map).
    return cv2.convertMaps(maps, None, cv2.CV_16SC2)  # type: ignore[call-overload]


class FrameRenderer:
    """Renders the leader's camera frames for one scenario (camera, tag, robot, pad)."""

    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.camera = Camera.from_spec(scenario.camera)
        leader = scenario.drones[scenario.leader_index]
        mount = scenario.vehicles[leader.vehicle].camera_mount_m
        self.camera_in_body: Pose = camera_in_body(np.radians(scenario.camera.pitch_down_deg),
                                                   np.asarray(mount, dtype=float))
        self.tag_in_platform: Pose = tag_in_platform(scenario.tag)
        self._r_bc = self.camera_in_body.rotation.as_matrix()
        self._p_bc = self.camera_in_body.position
        self._r_pt = self.tag_in_platform.rotation.as_matrix()
        self._p_pt = self.tag_in_platform.position
        self.gain = scenario.camera.exposure_s / _REFERENCE_EXPOSURE_S
        cam = self.camera
        self._size = (cam.width, cam.height)
        self._floor, self._panorama, pan_width = _scene_textures(cam.width, cam.height,
                                                                 float(cam.fx))
        self._pan_width = pan_width
        self._floor_from_texel = np.array(
            [[_FLOOR_TEXEL_M, 0, -0.5 * _FLOOR_TEXELS * _FLOOR_TEXEL_M],
             [0, _FLOOR_TEXEL_M, -0.5 * _FLOOR_TEXELS * _FLOOR_TEXEL_M], [0, 0, 1]])
        self._noise_pos: np.ndarray | None = None
        self._noise_neg: np.ndarray | None = None
        self._distort_maps = distortion_maps(cam) if cam.has_distortion else None
        self._robot_local = self._robot_polygons()
        half_outer = 0.5 * scenario.tag.size_m * CELLS_TOTAL / 8
        self._tag_outer = np.array([[-half_outer, half_outer, 0], [half_outer, half_outer, 0],
                                    [half_outer, -half_outer, 0], [-half_outer, -half_outer, 0]])
        self._k_inv = np.linalg.inv(cam.K)
        self._tag_textures: dict[int, np.ndarray] = {}
        self._ideal = np.zeros((cam.height, cam.width), np.uint8)
        self._mask = np.zeros((cam.height, cam.width), np.uint8)

    # --- assets -------------------------------------------------------------------------------

    def _robot_polygons(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Side facets (S, 4, 3) and their outward normals (S, 3) of the robot's cylinder, and
        the pad disc (S, 3), in the platform frame (pad surface at z = 0)."""
        radius = self.scenario.robot.body_radius_m
        height = self.scenario.pad.height_m
        angles = np.linspace(0, 2 * np.pi, _SIDES, endpoint=False)
        ring = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(_SIDES)])
        top = ring * [radius, radius, 0]
        bottom = top - [0, 0, height]
        nxt = np.roll(np.arange(_SIDES), -1)
        sides = np.stack([bottom, bottom[nxt], top[nxt], top], axis=1)
        mid = angles + np.pi / _SIDES
        normals = np.column_stack([np.cos(mid), np.sin(mid), np.zeros(_SIDES)])
        pad = ring * [self.scenario.pad.radius_m, self.scenario.pad.radius_m, 0]
        return sides, normals, pad

    def _ensure_noise(self, rng: np.random.Generator) -> None:
        if self._noise_pos is not None:
            return
        shape = (self.camera.height + _NOISE_MARGIN, self.camera.width + _NOISE_MARGIN)
        noise = np.rint(rng.normal(0.0, self.scenario.camera_sensor.noise_std, shape))
        self._noise_pos = np.clip(noise, 0, 255).astype(np.uint8)
        self._noise_neg = np.clip(-noise, 0, 255).astype(np.uint8)

    # --- geometry -----------------------------------------------------------------------------

    def camera_pose(self, leader_position, leader_quat) -> Pose:
        """The camera's pose in the world at the leader's pose."""
        leader = Pose(np.asarray(leader_position, float), Rotation.from_quat(leader_quat))
        return leader.compose(self.camera_in_body)

    def tag_corners_cam(self, leader_position, leader_quat, platform_position,
                        platform_yaw, tag_frame_points: np.ndarray) -> np.ndarray:
        """Tag-frame points (M, 3) -> camera frame (M, 3), for tests and the sweep."""
        world_from_tag = Pose(np.asarray(platform_position, float),
                              Rotation.from_euler("z", platform_yaw)).compose(self.tag_in_platform)
        cam = self.camera_pose(leader_position, leader_quat)
        return cam.inverse().transform(world_from_tag.transform(tag_frame_points))

    # --- drawing ------------------------------------------------------------------------------

    def _draw_background_and_floor(self, frame: np.ndarray, r_cw: np.ndarray,
                                   p_cw: np.ndarray, cam_yaw: float, cam_pitch: float) -> None:
        cam = self.camera
        # Sky half-plane: pixels whose ray rises above _SKY_RAY_Z in the world.
        up = r_cw[:, 2] @ self._k_inv  # world-z of the (unnormalised) ray through (u, v, 1)
        corners = np.array([[0, 0], [cam.width - 1, 0], [cam.width - 1, cam.height - 1],
                            [0, cam.height - 1]], float)
        sky = self._half_plane_polygon(corners, up, cam)
        # The floor is warped only into the rows below the highest floor pixel.
        floor = self._half_plane_polygon(corners, -up, cam, -_SKY_RAY_Z)
        if len(floor) >= 3:
            top = int(np.clip(np.floor(floor[:, 1].min()) - 1, 0, cam.height - 1))
            plane = np.column_stack([r_cw[:, 0], r_cw[:, 1], p_cw])  # world (x, y, 1) -> cam
            shift = np.array([[1.0, 0, 0], [0, 1, -top], [0, 0, 1]])
            homography = shift @ cam.K @ plane @ self._floor_from_texel
            cv2.warpPerspective(self._floor, homography, (cam.width, cam.height - top),
                                dst=frame[top:], flags=cv2.INTER_NEAREST,
                                borderMode=cv2.BORDER_WRAP)
        if len(sky) < 3:
            return
        col = int(-cam_yaw * cam.fx) % self._pan_width  # turning left moves the scene right
        row = int(np.clip(cam.height - cam_pitch * cam.fy, 0, 2 * cam.height))
        background = self._panorama[row: row + cam.height, col: col + cam.width]
        self._mask[:] = 0
        cv2.fillConvexPoly(self._mask, np.rint(sky * (1 << _SUBPIXEL_BITS)).astype(np.int32),
                           255, shift=_SUBPIXEL_BITS)
        cv2.copyTo(background, self._mask, frame)

    def _half_plane_polygon(self, rect: np.ndarray, up: np.ndarray, cam: Camera,
                            threshold: float = _SKY_RAY_Z) -> np.ndarray:
        """The part of the image rectangle where `up` . ray / |ray| exceeds `threshold`
        (with `up` = world z: where the ray rises above that slope)."""
        homogeneous = np.column_stack([rect, np.ones(len(rect))])
        rise = (homogeneous @ up) / np.linalg.norm(homogeneous @ self._k_inv.T, axis=1)
        rise = rise - threshold
        out = []
        for i in range(4):
            a, b = rect[i], rect[(i + 1) % 4]
            fa, fb = rise[i], rise[(i + 1) % 4]
            if fa >= 0:
                out.append(a)
            if (fa >= 0) != (fb >= 0):
                # the unit-ray normalisation is nearly constant along an edge: linear root
                out.append(a + (b - a) * fa / (fa - fb))
        return np.array(out)

    def _to_fixed_point(self, points_cam: np.ndarray) -> np.ndarray:
        """Camera-frame points (..., 3), z > 0 -> ideal pinhole pixels in fill's fixed point."""
        cam = self.camera
        pixels = points_cam[..., :2] / points_cam[..., 2:3] * [cam.fx, cam.fy] + [cam.cx, cam.cy]
        limit = 8.0 * max(self._size)  # keep fixed-point vertices inside int32
        pixels = np.clip(pixels, -limit, limit)
        return np.rint(pixels * (1 << _SUBPIXEL_BITS)).astype(np.int32)

    def _fill(self, frame: np.ndarray, polygon_cam: np.ndarray, grey: int) -> None:
        clipped = _clip_near(polygon_cam)
        if len(clipped) >= 3:
            cv2.fillConvexPoly(frame, self._to_fixed_point(clipped), int(grey),
                               shift=_SUBPIXEL_BITS)

    def _draw_robot(self, frame: np.ndarray, cam_from_platform) -> None:
        r_cp, p_cp = cam_from_platform
        sides, normals, pad = self._robot_local
        sides_cam = sides @ r_cp.T + p_cp  # (S, 4, 3)
        normals_cam = normals @ r_cp.T
        # A facet faces the camera when its outward normal points back toward the origin.
        facing = np.einsum("ij,ij->i", normals_cam, sides_cam.mean(axis=1)) < 0
        light = np.clip(-normals_cam[:, 0] * 0.3 - normals_cam[:, 2] * 0.7, 0, 1)
        greys = _BODY_GREY_MIN + (_BODY_GREY_MAX - _BODY_GREY_MIN) * light
        visible = np.flatnonzero(facing)
        if np.all(sides_cam[visible, :, 2] >= _NEAR_M):  # common case: project all at once
            pixels = self._to_fixed_point(sides_cam[visible])
            for polygon, grey in zip(pixels, greys[visible], strict=True):
                cv2.fillConvexPoly(frame, polygon, int(grey), shift=_SUBPIXEL_BITS)
        else:
            for i in visible:
                self._fill(frame, sides_cam[i], greys[i])
        pad_cam = pad @ r_cp.T + p_cp
        if r_cp[:, 2] @ pad_cam.mean(axis=0) < 0:  # the pad's top is seen from above
            self._fill(frame, pad_cam, _PAD_GREY)

    def _draw_tag(self, frame: np.ndarray, cam_from_tag) -> tuple[int, int, int, int] | None:
        """Warps the tag's texture into its bounding box; returns the box (x0, y0, x1, y1)."""
        r, t = cam_from_tag
        outer = self._tag_outer @ r.T + t
        if np.any(outer[:, 2] < _NEAR_M):
            return None
        if r[:, 2] @ t <= 0:  # tag z points into the tag: seen from behind, the plate's back
            self._fill(frame, outer, _TAG_BACK_GREY)
            return None
        pixels = self.camera.project(outer) if not self.camera.has_distortion else (
            outer[:, :2] / outer[:, 2:3] * [self.camera.fx, self.camera.fy]
            + [self.camera.cx, self.camera.cy])
        x0, y0 = np.floor(pixels.min(axis=0)).astype(int) - 1
        x1, y1 = np.ceil(pixels.max(axis=0)).astype(int) + 2
        x0, y0 = max(x0, 0), max(y0, 0)
        x1, y1 = min(x1, self.camera.width), min(y1, self.camera.height)
        if x1 - x0 < 2 or y1 - y0 < 2:
            return None
        edge_px = float(np.max(np.linalg.norm(pixels - np.roll(pixels, 1, axis=0), axis=1)))
        # Each pixel integrates the light over its area: the tag is warped at `ss` x `ss`
        # samples per pixel and box-filtered down (INTER_AREA). Without it, point-sampled
        # edges alias and bias AprilTag's corners by ~0.3 px at 2 m (1-2 cm in range).
        ss = next(f for limit, f in _SUPERSAMPLING if edge_px <= limit)
        # Smallest texture with at most one texel per sample: sharp edges, little aliasing.
        per_cell = next((k for k in _TEXELS_PER_CELL if k * CELLS_TOTAL >= edge_px * ss),
                        _TEXELS_PER_CELL[-1])
        texture = self._tag_textures.get(per_cell)
        if texture is None:  # the bitmap printed: matte white and black, not 255 and 0
            bitmap = tag36h11_texture(self.scenario.tag.tag_id, per_cell).astype(np.float32)
            texture = np.rint(_TAG_BLACK + bitmap * ((_TAG_WHITE - _TAG_BLACK) / 255.0))
            texture = self._tag_textures.setdefault(per_cell, texture.astype(np.uint8))
        cell = self.scenario.tag.size_m / 8
        # Texel (u, v) centre -> tag-frame (x, y): x = ((u + 0.5) / k - 5) cells.
        tag_from_texel = np.array([[cell / per_cell, 0, (0.5 / per_cell - 5) * cell],
                                   [0, cell / per_cell, (0.5 / per_cell - 5) * cell], [0, 0, 1]])
        box = (int(x0), int(y0), int(x1), int(y1))
        draw_textured_plane(frame, texture, self.camera.K, r, t, tag_from_texel, box, ss)
        return box

    # --- the frame ----------------------------------------------------------------------------

    def _poses(self, leader_position, leader_rotation: np.ndarray, platform_position,
               platform_yaw: float):
        """(R, p) pairs: world_from_cam, cam_from_platform, cam_from_tag."""
        r_wc = leader_rotation @ self._r_bc
        p_wc = np.asarray(leader_position, float) + leader_rotation @ self._p_bc
        c, s = np.cos(platform_yaw), np.sin(platform_yaw)
        r_wp = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        r_cp = r_wc.T @ r_wp
        p_cp = r_wc.T @ (np.asarray(platform_position, float) - p_wc)
        return (r_wc, p_wc), (r_cp, p_cp), (r_cp @ self._r_pt, r_cp @ self._p_pt + p_cp)

    def tag_motion_px(self, leader_position, leader_quat, leader_velocity, leader_body_rates,
                      platform_position, platform_yaw, platform_velocity, platform_yaw_rate,
                      duration_s: float) -> np.ndarray:
        """Mean pixel displacement (2,) of the tag's corners from the start to the end of an
        interval `duration_s` centred on now, from the relative motion (constant velocities
        in the world, body rates in the leader's body frame, yaw rate of the platform)."""
        ends = []
        rotation = _quat_matrix(leader_quat)
        for sign in (-0.5, 0.5):
            dt = sign * duration_s
            position = np.asarray(leader_position, float) + dt * np.asarray(leader_velocity)
            turn = cv2.Rodrigues(dt * np.asarray(leader_body_rates, float))[0]
            pad = np.asarray(platform_position, float) + dt * np.asarray(platform_velocity)
            _, _, (r_ct, p_ct) = self._poses(position, rotation @ turn, pad,
                                             platform_yaw + dt * platform_yaw_rate)
            corners = self._tag_outer @ r_ct.T + p_ct
            if np.any(corners[:, 2] < _NEAR_M):
                return np.zeros(2)
            ends.append(self.camera.project(corners).mean(axis=0))
        return ends[1] - ends[0]

    def render(self, leader: LeaderState, platform: PlatformState,
               rng: np.random.Generator) -> np.ndarray:
        """One grayscale frame (H, W) uint8 at mid-exposure, seen by `leader` of `platform`.
        `rng` draws the sensor noise (the noise table on the first call, then its offsets)."""
        leader_position, leader_quat = leader.position, leader.quaternion
        leader_velocity, leader_body_rates = leader.velocity, leader.body_rates
        platform_position, platform_yaw = platform.position, platform.yaw
        platform_velocity, platform_yaw_rate = platform.velocity, platform.yaw_rate
        self._ensure_noise(rng)
        (r_wc, p_wc), cam_from_platform, cam_from_tag = self._poses(
            leader_position, _quat_matrix(leader_quat), platform_position, float(platform_yaw))
        axis = r_wc[:, 2]  # optical axis in the world
        frame: np.ndarray = self._ideal
        self._draw_background_and_floor(frame, r_wc.T, -r_wc.T @ p_wc,
                                        float(np.arctan2(axis[1], axis[0])),
                                        float(np.arcsin(np.clip(axis[2], -1, 1))))
        self._draw_robot(frame, cam_from_platform)
        box = self._draw_tag(frame, cam_from_tag)
        if self._distort_maps is not None:
            frame = cv2.remap(frame, *self._distort_maps, cv2.INTER_LINEAR)
        else:
            frame = frame.copy()
        if box is not None:
            motion = self.tag_motion_px(leader_position, leader_quat, leader_velocity,
                                        leader_body_rates, platform_position, platform_yaw,
                                        platform_velocity, platform_yaw_rate,
                                        self.scenario.camera.exposure_s)
            self._blur_region(frame, box, motion)
        if self.scenario.camera_sensor.defocus_sigma_px > 0:
            cv2.GaussianBlur(frame, (0, 0), self.scenario.camera_sensor.defocus_sigma_px, dst=frame)
        if self.gain != 1.0:
            cv2.convertScaleAbs(frame, dst=frame, alpha=self.gain)
        if self.scenario.camera_sensor.noise_std > 0:
            # One offset for both halves of the same signed table: frame + noise, saturated.
            dx, dy = rng.integers(0, _NOISE_MARGIN, size=2)
            h, w = frame.shape
            assert self._noise_pos is not None and self._noise_neg is not None  # _ensure_noise
            cv2.add(frame, self._noise_pos[dy: dy + h, dx: dx + w], dst=frame)
            cv2.subtract(frame, self._noise_neg[dy: dy + h, dx: dx + w], dst=frame)
        return frame

    def _blur_region(self, frame: np.ndarray, box: tuple[int, int, int, int],
                     motion_px: np.ndarray) -> None:
        """Motion blur over the tag's box grown by the blur length (the scene around the tag
        moves with it: the tag is what the detector sees, so that is where blur matters)."""
        length = float(np.hypot(*motion_px))
        if length < 0.5:
            return
        grow = int(np.ceil(length)) + 2
        h, w = frame.shape
        x0, y0 = max(box[0] - grow, 0), max(box[1] - grow, 0)
        x1, y1 = min(box[2] + grow, w), min(box[3] + grow, h)
        region = frame[y0:y1, x0:x1]
        region[:] = cv2.filter2D(region, -1, _line_kernel(motion_px),
                                 borderType=cv2.BORDER_REPLICATE)


def leader_pose_viewing_tag(renderer: FrameRenderer, platform_position, platform_yaw: float,
                            range_m: float, azimuth_rad: float = 0.0
                            ) -> tuple[np.ndarray, np.ndarray]:
    """A leader pose (position (3,), quaternion (4,) x, y, z, w) whose camera sees the tag's
    centre on its optical axis from `range_m`, the body level and yawed toward the tag.

    `azimuth_rad` is the viewing angle: the horizontal angle between the tag's outward face
    normal and the line from the tag to the camera (0: straight in front). The camera sits on
    its own optical axis, so it is above the tag by the camera's pitch. For the sweep, the
    tests and the benchmark: poses at a chosen range and angle."""
    yaw_p = float(platform_yaw)
    c, s = np.cos(yaw_p), np.sin(yaw_p)
    r_wp = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    tag_world = np.asarray(platform_position, float) + r_wp @ renderer._p_pt
    pitch = np.radians(renderer.scenario.camera.pitch_down_deg)
    outward = yaw_p + np.pi + azimuth_rad  # direction from the tag toward the camera
    direction = np.array([np.cos(outward) * np.cos(pitch), np.sin(outward) * np.cos(pitch),
                          np.sin(pitch)])
    camera_world = tag_world + range_m * direction
    yaw_leader = outward - np.pi
    quat = np.array([0.0, 0.0, np.sin(yaw_leader / 2), np.cos(yaw_leader / 2)])
    leader_position = camera_world - _quat_matrix(quat) @ renderer._p_bc
    return leader_position, quat
