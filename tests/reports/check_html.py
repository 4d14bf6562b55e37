#!/usr/bin/python3
"""Checks that an HTML file is well formed (every non-void element closed, in order; no stray
end tags) and lists its images, as JSON: {"ok": bool, "errors": [...], "images": [{"src",
"width", "height"}], "text": the page's visible text}. Uses the standard library's parser only.

usage: check_html.py PAGE.html"""
import json
import sys
from html.parser import HTMLParser

VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source", "track", "wbr"}


class Checker(HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack, self.errors, self.images, self.text = [], [], [], []
        self.in_script = False

    def handle_starttag(self, tag, attrs):
        if tag == "img":
            a = dict(attrs)
            self.images.append({"src": a.get("src"), "width": a.get("width"), "height": a.get("height")})
        if tag not in VOID:
            self.stack.append((tag, self.getpos()))
        self.in_script = self.in_script or tag in ("script", "style")

    def handle_endtag(self, tag):
        if tag in VOID:
            return
        if not self.stack or self.stack[-1][0] != tag:
            self.errors.append(f"line {self.getpos()[0]}: </{tag}> does not close {self.stack[-1] if self.stack else 'anything'}")
            return
        self.stack.pop()
        if tag in ("script", "style"):
            self.in_script = False

    def handle_data(self, data):
        if not self.in_script:
            self.text.append(data)


c = Checker()
c.feed(open(sys.argv[1], encoding="utf-8").read())
c.close()
for tag, pos in c.stack:
    c.errors.append(f"line {pos[0]}: <{tag}> never closed")
print(json.dumps({"ok": not c.errors, "errors": c.errors, "images": c.images, "text": " ".join(c.text)}))
