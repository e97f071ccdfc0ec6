extends RefCounted
## A QR code encoder (ISO/IEC 18004) for the lobby's join links: byte mode, error correction
## level M, versions 1–6 (up to 106 bytes). Follows Project Nayuki's reference construction.
## encode(text) -> Array of rows of bools (true = dark), or [] when the text is too long.

# Data codewords, error-correction codewords per block and block count for level M.
const DATA_CODEWORDS := [0, 16, 28, 44, 64, 86, 108]
const EC_PER_BLOCK := [0, 10, 16, 26, 18, 24, 16]
const BLOCKS := [0, 1, 1, 1, 2, 2, 4]
const MAX_VERSION := 6


## mask: 0–7, or −1 to pick the mask with the lowest penalty.
static func encode(text: String, mask: int = -1) -> Array:
	var data := text.to_utf8_buffer()
	var version := 1
	while version <= MAX_VERSION and data.size() > DATA_CODEWORDS[version] - 2:
		version += 1
	if version > MAX_VERSION:
		return []
	var codewords := _interleave(_data_codewords(data, version), version)
	var size := 17 + 4 * version
	var modules := []
	var function := []
	for y in size:
		modules.append([])
		function.append([])
		modules[y].resize(size)
		modules[y].fill(false)
		function[y].resize(size)
		function[y].fill(false)
	_draw_function_patterns(modules, function, version)
	_draw_codewords(modules, function, codewords)
	var best := mask
	if mask < 0:
		var lowest := 1 << 30
		for candidate in 8:
			_apply_mask(modules, function, candidate)
			_draw_format(modules, function, candidate)
			var score := _penalty(modules)
			if score < lowest:
				lowest = score
				best = candidate
			_apply_mask(modules, function, candidate)
	_apply_mask(modules, function, best)
	_draw_format(modules, function, best)
	return modules


static func _data_codewords(data: PackedByteArray, version: int) -> PackedByteArray:
	var bits := []
	_append_bits(bits, 0b0100, 4)
	_append_bits(bits, data.size(), 8)
	for byte in data:
		_append_bits(bits, byte, 8)
	var capacity: int = DATA_CODEWORDS[version] * 8
	_append_bits(bits, 0, mini(4, capacity - bits.size()))
	_append_bits(bits, 0, (8 - bits.size() % 8) % 8)
	var pad := 0xEC
	while bits.size() < capacity:
		_append_bits(bits, pad, 8)
		pad = 0x11 if pad == 0xEC else 0xEC
	var result := PackedByteArray()
	for i in range(0, bits.size(), 8):
		var byte := 0
		for j in 8:
			byte = (byte << 1) | bits[i + j]
		result.append(byte)
	return result


static func _append_bits(bits: Array, value: int, count: int) -> void:
	for i in range(count - 1, -1, -1):
		bits.append((value >> i) & 1)


static func _interleave(data: PackedByteArray, version: int) -> PackedByteArray:
	var blocks: int = BLOCKS[version]
	var per_block: int = DATA_CODEWORDS[version] / blocks
	var divisor := _rs_divisor(EC_PER_BLOCK[version])
	var data_blocks := []
	var ec_blocks := []
	for b in blocks:
		var block := data.slice(b * per_block, (b + 1) * per_block)
		data_blocks.append(block)
		ec_blocks.append(_rs_remainder(block, divisor))
	var result := PackedByteArray()
	for i in per_block:
		for block in data_blocks:
			result.append(block[i])
	for i in divisor.size():
		for block in ec_blocks:
			result.append(block[i])
	return result


static func _gf_multiply(x: int, y: int) -> int:
	var z := 0
	for i in range(7, -1, -1):
		z = (z << 1) ^ ((z >> 7) * 0x11D)
		z ^= ((y >> i) & 1) * x
	return z


static func _rs_divisor(degree: int) -> PackedByteArray:
	var result := PackedByteArray()
	result.resize(degree)
	result.fill(0)
	result[degree - 1] = 1
	var root := 1
	for i in degree:
		for j in degree:
			result[j] = _gf_multiply(result[j], root)
			if j + 1 < degree:
				result[j] ^= result[j + 1]
		root = _gf_multiply(root, 0x02)
	return result


static func _rs_remainder(data: PackedByteArray, divisor: PackedByteArray) -> PackedByteArray:
	var result := PackedByteArray()
	result.resize(divisor.size())
	result.fill(0)
	for byte in data:
		var factor := byte ^ result[0]
		result.remove_at(0)
		result.append(0)
		for i in divisor.size():
			result[i] ^= _gf_multiply(divisor[i], factor)
	return result


static func _put(modules: Array, function: Array, x: int, y: int, dark: bool) -> void:
	modules[y][x] = dark
	function[y][x] = true


static func _draw_function_patterns(modules: Array, function: Array, version: int) -> void:
	var size := modules.size()
	for i in size:
		_put(modules, function, 6, i, i % 2 == 0)
		_put(modules, function, i, 6, i % 2 == 0)
	for centre in [Vector2i(3, 3), Vector2i(size - 4, 3), Vector2i(3, size - 4)]:
		for dy in range(-4, 5):
			for dx in range(-4, 5):
				var x: int = centre.x + dx
				var y: int = centre.y + dy
				if x >= 0 and x < size and y >= 0 and y < size:
					var distance := maxi(absi(dx), absi(dy))
					_put(modules, function, x, y, distance != 2 and distance != 4)
	if version >= 2:
		var at := size - 7
		for dy in range(-2, 3):
			for dx in range(-2, 3):
				_put(modules, function, at + dx, at + dy, maxi(absi(dx), absi(dy)) != 1)
	_draw_format(modules, function, 0)


static func _draw_format(modules: Array, function: Array, mask: int) -> void:
	var data := mask  # level M is 0b00
	var remainder := data
	for i in 10:
		remainder = (remainder << 1) ^ ((remainder >> 9) * 0x537)
	var bits := ((data << 10) | remainder) ^ 0x5412
	var size := modules.size()
	for i in 6:
		_put(modules, function, 8, i, (bits >> i) & 1 == 1)
	_put(modules, function, 8, 7, (bits >> 6) & 1 == 1)
	_put(modules, function, 8, 8, (bits >> 7) & 1 == 1)
	_put(modules, function, 7, 8, (bits >> 8) & 1 == 1)
	for i in range(9, 15):
		_put(modules, function, 14 - i, 8, (bits >> i) & 1 == 1)
	for i in 8:
		_put(modules, function, size - 1 - i, 8, (bits >> i) & 1 == 1)
	for i in range(8, 15):
		_put(modules, function, 8, size - 15 + i, (bits >> i) & 1 == 1)
	_put(modules, function, 8, size - 8, true)


static func _draw_codewords(modules: Array, function: Array, codewords: PackedByteArray) -> void:
	var size := modules.size()
	var i := 0
	var right := size - 1
	while right >= 1:
		if right == 6:
			right = 5
		for vert in size:
			for j in 2:
				var x := right - j
				var upward := ((right + 1) & 2) == 0
				var y := size - 1 - vert if upward else vert
				if not function[y][x] and i < codewords.size() * 8:
					modules[y][x] = (codewords[i >> 3] >> (7 - (i & 7))) & 1 == 1
					i += 1
		right -= 2


static func _apply_mask(modules: Array, function: Array, mask: int) -> void:
	var size := modules.size()
	for y in size:
		for x in size:
			if not function[y][x] and _masked(mask, x, y):
				modules[y][x] = not modules[y][x]


static func _masked(mask: int, x: int, y: int) -> bool:
	match mask:
		0:
			return (x + y) % 2 == 0
		1:
			return y % 2 == 0
		2:
			return x % 3 == 0
		3:
			return (x + y) % 3 == 0
		4:
			return (x / 3 + y / 2) % 2 == 0
		5:
			return x * y % 2 + x * y % 3 == 0
		6:
			return (x * y % 2 + x * y % 3) % 2 == 0
	return ((x + y) % 2 + x * y % 3) % 2 == 0


## Rules 1, 2 and 4 of the standard's penalty (long runs, 2×2 blocks, dark/light balance).
static func _penalty(modules: Array) -> int:
	var size := modules.size()
	var score := 0
	var dark := 0
	for a in size:
		var run_row := 1
		var run_col := 1
		for b in size:
			dark += int(modules[a][b])
			if b > 0:
				run_row = run_row + 1 if modules[a][b] == modules[a][b - 1] else 1
				run_col = run_col + 1 if modules[b][a] == modules[b - 1][a] else 1
				score += (3 if run_row == 5 else 1 if run_row > 5 else 0)
				score += (3 if run_col == 5 else 1 if run_col > 5 else 0)
			if a > 0 and b > 0:
				var c: bool = modules[a][b]
				if c == modules[a - 1][b] and c == modules[a][b - 1] and c == modules[a - 1][b - 1]:
					score += 3
	var total := size * size
	score += (absi(dark * 20 - total * 10) + total - 1) / total * 10
	return score
