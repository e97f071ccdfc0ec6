extends Node
## The beat, audible and visible: a soft click on every beat the game's clock crosses, and a
## `pulse` value that eases from 1 down to 0 over half a second (no flashing).

signal beat(number: int)

const RATE := 22050
const PULSE_S := 0.5

var pulse := 0.0
var _last := -1
var _player: AudioStreamPlayer


func _ready() -> void:
	_player = AudioStreamPlayer.new()
	_player.stream = _click()
	_player.volume_db = -6.0
	add_child(_player)


## Called with the game's beat count (a float); clicks when it reaches a new whole beat.
func update(beat_count: float) -> void:
	var whole := floori(beat_count)
	if _last >= 0 and whole > _last:
		_player.play()
		pulse = 1.0
		beat.emit(whole)
	_last = whole


func _process(delta: float) -> void:
	pulse = maxf(0.0, pulse - delta / PULSE_S)


static func _click() -> AudioStreamWAV:
	var samples := int(RATE * 0.15)
	var data := PackedByteArray()
	data.resize(samples * 2)
	for i in samples:
		var t := float(i) / RATE
		var value := sin(TAU * 660.0 * t) * exp(-t * 30.0) * 0.6
		data.encode_s16(i * 2, int(value * 32767))
	var wav := AudioStreamWAV.new()
	wav.format = AudioStreamWAV.FORMAT_16_BITS
	wav.mix_rate = RATE
	wav.data = data
	return wav
