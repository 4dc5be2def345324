# Scene randomisation at collection: hypergoal-collect --randomize LEVEL, hypergoal-sim goal --randomize LEVEL.
# Each episode draws, from its seed (a stream of its own, so the layout is the same with or without it):
#   light   the key and fill lights turn about the vertical through the table centre by +-yaw_rad and tilt about
#           the horizontal y axis by +-pitch_rad; their diffuse intensity is scaled by a gain drawn from
#           intensity_gain, the headlight's by one from headlight_gain; every light's red is scaled by 1 + t and
#           its blue by 1 - t, t drawn from +-colour_temperature (warmer or cooler light, the same for all lights)
#   table   one of textures (compiled into the scene: plain, mottled, speckle, grid, checker) and a colour: the
#           table's own colour with its saturation scaled by a gain from saturation_gain (0: grey), then its
#           brightness by one from value_gain; it stays a wood or grey tone, never one of the goal colours
#   camera  a pose offset, +-pos_m per axis [m] and +-rot_rad per axis-angle component [rad]
# The colours that carry a goal's meaning (plates, cubes, zones, drawers, handles) are never changed.
# none must leave the scene as compiled (it renders byte for byte what no --randomize renders).
levels:
  none:
    light: {yaw_rad: 0.0, pitch_rad: 0.0, intensity_gain: [1.0, 1.0], headlight_gain: [1.0, 1.0],
            colour_temperature: 0.0}
    table: {textures: [plain], value_gain: [1.0, 1.0], saturation_gain: [1.0, 1.0]}
    camera: {pos_m: 0.0, rot_rad: 0.0}
  standard:
    light: {yaw_rad: 0.6, pitch_rad: 0.15, intensity_gain: [0.75, 1.25], headlight_gain: [0.8, 1.2],
            colour_temperature: 0.08}
    table: {textures: [plain, mottled, speckle, grid], value_gain: [0.8, 1.2], saturation_gain: [0.5, 1.2]}
    camera: {pos_m: 0.01, rot_rad: 0.02}
  strong:
    light: {yaw_rad: 1.2, pitch_rad: 0.3, intensity_gain: [0.55, 1.45], headlight_gain: [0.6, 1.4],
            colour_temperature: 0.15}
    table: {textures: [plain, mottled, speckle, grid, checker], value_gain: [0.6, 1.35], saturation_gain: [0.0, 1.3]}
    camera: {pos_m: 0.02, rot_rad: 0.04}
