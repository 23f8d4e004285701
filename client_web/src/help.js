// The one-screen "how to play" dialog, shared by the lobby and the match view.

const dialog = () => document.getElementById('help');

export function toggleHelp() {
  const d = dialog();
  if (d.open) d.close();
  else d.showModal();
}

export function openHelp() {
  if (!dialog().open) dialog().showModal();
}
