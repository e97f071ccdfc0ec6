extends RefCounted
## Every text a viewer reads goes through Godot's TranslationServer. The catalogue is
## i18n/texts.csv (keys, en, ja); it is read here at start-up, so the display runs from the
## project folder without the editor's import step.

const CATALOGUE := "res://i18n/texts.csv"


static func install(locale: String) -> void:
	var file := FileAccess.open(CATALOGUE, FileAccess.READ)
	if file == null:
		push_error("no catalogue at %s" % CATALOGUE)
		return
	var header := file.get_csv_line()
	var translations := []
	for column in range(1, header.size()):
		var translation := Translation.new()
		translation.locale = header[column]
		translations.append(translation)
	while not file.eof_reached():
		var line := file.get_csv_line()
		if line.size() < header.size() or line[0] == "":
			continue
		for column in range(1, header.size()):
			translations[column - 1].add_message(line[0], line[column].c_unescape())
	for translation in translations:
		TranslationServer.add_translation(translation)
	TranslationServer.set_locale(locale if locale != "" else OS.get_locale_language())
