from setuptools import find_packages, setup

package_name = 'kcs_foxglove'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/layouts',
         ['layouts/kcs_live.json', 'layouts/kcs_bag.json']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='KCS autopilot maintainers',
    maintainer_email='maintainers@kcs-autopilot.org',
    description='Live view: a Foxglove WebSocket bridge of the KCS topics, and Foxglove layouts.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'foxglove_bridge = kcs_foxglove.foxglove_bridge:main',
        ],
    },
)
