// Small DOM builders shared by the lobby and the editor.

/** A `<button type="button">` with `text`, calling `onClick`; optional `className` and `title`. */
export function button(text, onClick, className = '', title = '') {
  const b = document.createElement('button');
  Object.assign(b, { type: 'button', className, textContent: text, onclick: onClick });
  if (title) b.title = title;
  return b;
}

/** A list item holding only `text`. */
export function listItem(text, className = '') {
  const li = document.createElement('li');
  li.className = className;
  li.textContent = text;
  return li;
}
